// Bounds, softness and back-off margins of an optimal-control problem
// (problem.h), as run-time data apart from the functors.
//
// Every inequality is a row lo <= g <= hi (either side may be infinite):
//   input bounds     g = u_k[i],          stages 0 .. N-1
//   state bounds     g = x_k[i],          stages 1 .. N (x_0 is the measurement)
//   path constraints g = h(x_k, u_k, p_k)[i],  stages 0 .. N-1
//   terminal         g = h_N(x_N, p_N)[i]
// A row may be
//   soft:     lo - s <= g <= hi + s with a slack s >= 0 per side costing
//             l1 s + 1/2 l2 s^2, so that an infeasible problem still has a
//             solution (and the solver's Summary says how far it is violated);
//             an l1 above the row's multiplier makes the softening exact;
//   backed off by a margin m >= 0: the solver enforces lo + m <= g <= hi - m on
//             the nominal prediction, to leave room for the model's error.
//
//   nmpc::OcpConstraints<CartPoleSwingUp> c;
//   c.BoundInput(0, -20.0, 20.0);                              // |F| <= 20 N
//   c.BoundState(0, -1.0, 1.0).Soft(1e3, 1e2).BackOff(0.02);   // |x| <= 1 m
#ifndef NMPC_OCP_CONSTRAINTS_H_
#define NMPC_OCP_CONSTRAINTS_H_

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "nmpc/ocp/problem.h"

namespace nmpc {

struct InequalityBound {
  double lo = -INFINITY, hi = INFINITY;
  bool soft = false;
  double l1 = 0.0, l2 = 0.0;  // soft: the slack's linear and quadratic weights
  double margin = 0.0;        // back-off: enforced lo + margin <= g <= hi - margin

  bool active() const { return std::isfinite(lo) || std::isfinite(hi); }
  double enforced_lo() const { return lo + margin; }
  double enforced_hi() const { return hi - margin; }

  // Make the row soft with slack weights l1 >= 0, l2 >= 0 (not both 0).
  InequalityBound& Soft(double linear, double quadratic) {
    soft = true;
    l1 = linear;
    l2 = quadratic;
    return *this;
  }
  InequalityBound& BackOff(double m) {
    margin = m;
    return *this;
  }
  // False (with a reason) for NaN bounds, lo > hi after the margin, a
  // negative or non-finite margin or slack weight.
  bool IsValid(std::string* why) const {
    auto fail = [why](const std::string& m) {
      if (why) *why = m;
      return false;
    };
    if (std::isnan(lo) || std::isnan(hi)) return fail("a bound is NaN");
    if (!(std::isfinite(margin) && margin >= 0.0)) return fail("margin must be finite and >= 0");
    if (enforced_lo() > enforced_hi()) {
      return fail("lo (" + std::to_string(lo) + ") + margin > hi (" + std::to_string(hi) +
                  ") - margin");
    }
    if (lo == INFINITY || hi == -INFINITY) return fail("lo = +inf or hi = -inf");
    if (soft && !(std::isfinite(l1) && std::isfinite(l2) && l1 >= 0.0 && l2 >= 0.0 &&
                  l1 + l2 > 0.0)) {
      return fail("soft weights need l1 >= 0, l2 >= 0, finite, not both 0");
    }
    return true;
  }
};

template <class Problem>
class OcpConstraints {
 public:
  using Traits = OcpTraits<Problem>;
  static constexpr int kNx = Traits::kNx, kNu = Traits::kNu, kNh = Traits::kNh,
                       kNhN = Traits::kNhN;

  // Each returns the row, to be made soft or backed off; throws
  // std::out_of_range for an index outside the problem's sizes.
  InequalityBound& BoundInput(int i, double lo, double hi) { return Set(&input_, i, lo, hi, "input"); }
  InequalityBound& BoundState(int i, double lo, double hi) { return Set(&state_, i, lo, hi, "state"); }
  InequalityBound& BoundPath(int i, double lo, double hi) { return Set(&path_, i, lo, hi, "path"); }
  InequalityBound& BoundTerminal(int i, double lo, double hi) {
    return Set(&terminal_, i, lo, hi, "terminal");
  }

  const std::array<InequalityBound, kNu>& input() const { return input_; }
  const std::array<InequalityBound, kNx>& state() const { return state_; }
  const std::array<InequalityBound, (kNh > 0 ? kNh : 1)>& path() const { return path_; }
  const std::array<InequalityBound, (kNhN > 0 ? kNhN : 1)>& terminal() const { return terminal_; }

  // False (with the row named) when a row is invalid.
  bool IsValid(std::string* why) const {
    return Check(input_, kNu, "input", why) && Check(state_, kNx, "state", why) &&
           Check(path_, kNh, "path", why) && Check(terminal_, kNhN, "terminal", why);
  }

 private:
  template <size_t N>
  static InequalityBound& Set(std::array<InequalityBound, N>* rows, int i, double lo, double hi,
                              const char* what) {
    const int n = std::string(what) == "path" ? kNh
                  : std::string(what) == "terminal" ? kNhN
                  : static_cast<int>(N);
    if (i < 0 || i >= n) {
      throw std::out_of_range(std::string("OcpConstraints: ") + what + " index " +
                              std::to_string(i) + " outside 0 .. " + std::to_string(n - 1));
    }
    InequalityBound& b = (*rows)[i];
    b.lo = lo;
    b.hi = hi;
    return b;
  }
  template <size_t N>
  static bool Check(const std::array<InequalityBound, N>& rows, int n, const char* what,
                    std::string* why) {
    for (int i = 0; i < n; ++i) {
      std::string reason;
      if (!rows[i].IsValid(&reason)) {
        if (why) *why = std::string(what) + " bound " + std::to_string(i) + ": " + reason;
        return false;
      }
    }
    return true;
  }

  std::array<InequalityBound, kNu> input_{};
  std::array<InequalityBound, kNx> state_{};
  std::array<InequalityBound, (kNh > 0 ? kNh : 1)> path_{};
  std::array<InequalityBound, (kNhN > 0 ? kNhN : 1)> terminal_{};
};

// A robot's joint limits (a model with lower(), upper(), velocity_limit()
// and effort_limit(), one value per joint, infinite for none: SerialChain
// from a URDF) as bounds of a problem whose state holds q at
// x[first_q ..] and dq at x[first_dq ..] and whose input holds the joint
// torques at u[first_tau ..]: lower_i <= q_i <= upper_i,
// |dq_i| <= velocity_i, |tau_i| <= effort_i, each a hard row (make rows
// soft or back them off through BoundState / BoundInput afterwards). Rows
// without a finite limit are left as they are.
//
//   nmpc::OcpConstraints<PandaReach> c;
//   nmpc::BoundJointLimits(panda, &c);
//   c.BoundState(7 + 3, -2.175, 2.175).BackOff(0.05);  // one row backed off
template <class Problem, class Model>
void BoundJointLimits(const Model& model, OcpConstraints<Problem>* c, int first_q = 0,
                      int first_dq = Model::kNq, int first_tau = 0) {
  for (int i = 0; i < Model::kNq; ++i) {
    const double lo = model.lower()[i], hi = model.upper()[i];
    const double v = model.velocity_limit()[i], e = model.effort_limit()[i];
    if (std::isfinite(lo) || std::isfinite(hi)) c->BoundState(first_q + i, lo, hi);
    if (std::isfinite(v)) c->BoundState(first_dq + i, -v, v);
    if (std::isfinite(e)) c->BoundInput(first_tau + i, -e, e);
  }
}

}  // namespace nmpc

#endif  // NMPC_OCP_CONSTRAINTS_H_
