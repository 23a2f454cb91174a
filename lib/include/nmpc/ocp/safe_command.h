// The command an optimal-control solver (SqpSolver, OcpIpopt) returns after
// a failed solve, and the clip of any command to the input bounds: both
// solvers' one rule.
//
//   In order of preference: the user's fallback (OcpFallback), if set and it
//   returns true with a finite input; else the plan's first input (the warm
//   start the solve began from: the previous plan, shifted); else zero.
//   Then clipped to the input bounds; an entry still not finite (a bound pair
//   that excludes nothing finite) takes a finite bound, else 0.
#ifndef NMPC_OCP_SAFE_COMMAND_H_
#define NMPC_OCP_SAFE_COMMAND_H_

#include <cmath>
#include <functional>

#include <Eigen/Core>

#include "nmpc/ocp/constraints.h"

namespace nmpc {

// Called with the measured state x[0 .. kNx) (possibly not finite: the
// failure may be that); writes u[0 .. kNu) and returns true, or returns
// false to decline. Must not throw.
using OcpFallback = std::function<bool(const double* x, double* u)>;

// The input bounds (enforced sides, margins applied; infinite where none),
// and the clip.
template <int kNu>
struct InputBox {
  using Input = Eigen::Matrix<double, kNu, 1>;
  Input lo = Input::Constant(-INFINITY), hi = Input::Constant(INFINITY);

  template <class Problem>
  static InputBox Of(const OcpConstraints<Problem>& c) {
    InputBox box;
    for (int i = 0; i < kNu; ++i) {
      const InequalityBound& b = c.input()[i];
      if (b.active()) {
        box.lo[i] = b.enforced_lo();
        box.hi[i] = b.enforced_hi();
      }
    }
    return box;
  }

  Input Clip(const Input& u) const { return u.cwiseMax(lo).cwiseMin(hi); }

  Input SafeCommand(const Input& plan_u0, const OcpFallback& fallback, const double* x0) const {
    Input u = plan_u0;
    if (fallback) {
      Input out = u;
      if (fallback(x0, out.data()) && out.allFinite()) u = out;
    }
    if (!u.allFinite()) u.setZero();
    Input c = Clip(u);
    for (int i = 0; i < kNu; ++i) {
      if (!std::isfinite(c[i])) c[i] = std::isfinite(lo[i]) ? lo[i] : hi[i];
      if (!std::isfinite(c[i])) c[i] = 0.0;
    }
    return c;
  }
};

}  // namespace nmpc

#endif  // NMPC_OCP_SAFE_COMMAND_H_
