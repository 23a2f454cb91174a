// Values and exact Jacobians of one stage of an optimal-control problem
// (problem.h), by forward-mode ceres::Jet: with x_i seeded e_i and u_j seeded
// e_{kNx + j}, one pass per functor gives
//   x_next = f(x, u, p),  A = df/dx,  B = df/du
//   r      = r(x, u, p),  Jx, Ju
//   h      = h(x, u, p),  Hx, Hu                  (if kNh > 0)
// and at the terminal stage r_N, h_N and their dx (on the same Jets, u's
// part of the seed left out: one instantiation of a user's helpers, say a
// forward kinematics shared by r and r_N, serves both).
// A problem's own DynamicsJacobian replaces the Jets for f, its
// ResidualJacobian those for r (with both and kNh == 0 no Jets run). Without
// Jacobians (null pointers) every functor runs on doubles; with A and B but
// Jx or Ju null, r alone runs on doubles (a constant residual Jacobian that
// the caller holds, kConstantResidualJacobian). Each call returns
// false when a functor does or a value or derivative is not finite.
//
// Shared by the SQP (sqp_solver.h), the Ipopt transcription
// (ipopt/ocp_ipopt.h) and the Jacobian check. No heap allocation.
#ifndef NMPC_OCP_STAGE_EVALUATOR_H_
#define NMPC_OCP_STAGE_EVALUATOR_H_

#include <Eigen/Core>
#include <ceres/jet.h>

#include "nmpc/common/scalar.h"
#include "nmpc/ocp/problem.h"

namespace nmpc {

template <class Problem>
class StageEvaluator {
 public:
  using Traits = OcpTraits<Problem>;
  static constexpr int kNx = Traits::kNx, kNu = Traits::kNu, kNr = Traits::kNr,
                       kNrN = Traits::kNrN, kNh = Traits::kNh, kNhN = Traits::kNhN;
  using State = typename Traits::State;
  using Input = typename Traits::Input;
  using StateMatrix = typename Traits::StateMatrix;
  using InputMatrix = typename Traits::InputMatrix;
  using Residual = Eigen::Matrix<double, kNr, 1>;
  using ResidualX = Eigen::Matrix<double, kNr, kNx>;
  using ResidualU = Eigen::Matrix<double, kNr, kNu>;
  // Zero-size blocks are stored with one unused row.
  static constexpr int kNrNs = kNrN > 0 ? kNrN : 1, kNhs = kNh > 0 ? kNh : 1,
                       kNhNs = kNhN > 0 ? kNhN : 1;
  using TerminalResidual = Eigen::Matrix<double, kNrNs, 1>;
  using TerminalResidualX = Eigen::Matrix<double, kNrNs, kNx>;
  using Path = Eigen::Matrix<double, kNhs, 1>;
  using PathX = Eigen::Matrix<double, kNhs, kNx>;
  using PathU = Eigen::Matrix<double, kNhs, kNu>;
  using Terminal = Eigen::Matrix<double, kNhNs, 1>;
  using TerminalX = Eigen::Matrix<double, kNhNs, kNx>;
  using Jet = typename Traits::StageJet;  // the Jets of a stage: x and u

  explicit StageEvaluator(const Problem& problem) : problem_(problem) {}
  const Problem& problem() const { return problem_; }
  Problem& mutable_problem() { return problem_; }

  // The dynamics alone, on doubles.
  bool Dynamics(const State& x, const Input& u, const double* p, State* x_next) const {
    return problem_.Dynamics(x.data(), u.data(), p, x_next->data()) && x_next->allFinite();
  }

  // Everything of stage k < N. Jacobian pointers null: values only (the
  // Jacobians are then all skipped).
  bool Evaluate(const State& x, const Input& u, const double* p, State* x_next, Residual* r,
                Path* h, StateMatrix* A = nullptr, InputMatrix* B = nullptr,
                ResidualX* Jx = nullptr, ResidualU* Ju = nullptr, PathX* Hx = nullptr,
                PathU* Hu = nullptr) {
    if (A == nullptr) {
      if (!problem_.Dynamics(x.data(), u.data(), p, x_next->data())) return false;
      if (!problem_.Residual(x.data(), u.data(), p, r->data())) return false;
      if constexpr (kNh > 0) {
        if (!problem_.PathConstraint(x.data(), u.data(), p, h->data())) return false;
        if (!h->allFinite()) return false;
      }
      return x_next->allFinite() && r->allFinite();
    }
    // The residual alone on doubles (a constant Jacobian the caller holds).
    const bool residual_only = Jx == nullptr || Ju == nullptr;
    if constexpr (!Traits::kHasDynamicsJacobian || !Traits::kHasResidualJacobian || kNh > 0) {
      if (!Traits::kHasDynamicsJacobian || kNh > 0 || !residual_only) {
        for (int i = 0; i < kNx; ++i) xj_[i] = Jet(x[i], i);
        for (int j = 0; j < kNu; ++j) uj_[j] = Jet(u[j], kNx + j);
      }
    }
    if constexpr (Traits::kHasDynamicsJacobian) {
      if (!problem_.DynamicsJacobian(x.data(), u.data(), p, x_next->data(), A->data(),
                                     B->data())) {
        return false;
      }
      if (!x_next->allFinite() || !A->allFinite() || !B->allFinite()) return false;
    } else {
      if (!problem_.Dynamics(xj_.data(), uj_.data(), p, fj_.data())) return false;
      if (!Unpack(fj_, x_next, A, B)) return false;
    }
    if (residual_only) {
      if (!problem_.Residual(x.data(), u.data(), p, r->data()) || !r->allFinite()) return false;
    } else if constexpr (Traits::kHasResidualJacobian) {
      if (!problem_.ResidualJacobian(x.data(), u.data(), p, r->data(), Jx->data(), Ju->data())) {
        return false;
      }
      if (!r->allFinite() || !Jx->allFinite() || !Ju->allFinite()) return false;
    } else {
      if (!problem_.Residual(xj_.data(), uj_.data(), p, rj_.data())) return false;
      if (!Unpack(rj_, r, Jx, Ju)) return false;
    }
    if constexpr (kNh > 0) {
      if (!problem_.PathConstraint(xj_.data(), uj_.data(), p, hj_.data())) return false;
      if (!Unpack(hj_, h, Hx, Hu)) return false;
    }
    return true;
  }

  // The terminal stage: r_N, h_N and (if Jx != null) their dx.
  bool EvaluateTerminal(const State& x, const double* p, TerminalResidual* r, Terminal* h,
                        TerminalResidualX* Jx = nullptr, TerminalX* Hx = nullptr) {
    if (Jx == nullptr) {
      if constexpr (kNrN > 0) {
        if (!problem_.TerminalResidual(x.data(), p, r->data()) || !r->allFinite()) return false;
      }
      if constexpr (kNhN > 0) {
        if (!problem_.TerminalConstraint(x.data(), p, h->data()) || !h->allFinite()) return false;
      }
      return true;
    }
    for (int i = 0; i < kNx; ++i) xj_[i] = Jet(x[i], i);
    if constexpr (kNrN > 0) {
      if (!problem_.TerminalResidual(xj_.data(), p, rt_.data())) return false;
      if (!UnpackTerminal(rt_, r, Jx)) return false;
    }
    if constexpr (kNhN > 0) {
      if (!problem_.TerminalConstraint(xj_.data(), p, ht_.data())) return false;
      if (!UnpackTerminal(ht_, h, Hx)) return false;
    }
    return true;
  }

 private:
  template <class Jets, class Value, class DX, class DU>
  static bool Unpack(const Jets& jets, Value* v, DX* dx, DU* du) {
    if (!AllFinite(jets)) return false;
    for (int i = 0; i < jets.size(); ++i) {
      (*v)[i] = jets[i].a;
      for (int j = 0; j < kNx; ++j) (*dx)(i, j) = jets[i].v[j];
      for (int j = 0; j < kNu; ++j) (*du)(i, j) = jets[i].v[kNx + j];
    }
    return true;
  }
  template <class Jets, class Value, class DX>
  static bool UnpackTerminal(const Jets& jets, Value* v, DX* dx) {
    if (!AllFinite(jets)) return false;
    for (int i = 0; i < jets.size(); ++i) {
      (*v)[i] = jets[i].a;
      if (dx == nullptr) continue;
      for (int j = 0; j < kNx; ++j) (*dx)(i, j) = jets[i].v[j];
    }
    return true;
  }

  Problem problem_;
  Eigen::Matrix<Jet, kNx, 1> xj_, fj_;
  Eigen::Matrix<Jet, kNu, 1> uj_;
  Eigen::Matrix<Jet, kNr, 1> rj_;
  Eigen::Matrix<Jet, kNhs, 1> hj_;
  Eigen::Matrix<Jet, kNrNs, 1> rt_;
  Eigen::Matrix<Jet, kNhNs, 1> ht_;
};

}  // namespace nmpc

#endif  // NMPC_OCP_STAGE_EVALUATOR_H_
