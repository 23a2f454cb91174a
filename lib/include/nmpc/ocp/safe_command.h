// The command an optimal-control solver (SqpSolver, OcpIpopt) returns after
// a failed solve, and the clip of any command to the input bounds: both
// solvers' one rule.
//
//   In order of preference: the user's fallback (OcpFallback), if set and it
//   returns true with a finite input; else the plan's first input (the warm
//   start the solve began from: the previous plan, shifted); else zero.
//   Then clipped to the hard input bounds (a soft input bound may be
//   exceeded at its cost, in the plan and in the command alike). Finite:
//   valid bounds (InequalityBound::IsValid) clip a finite input to a finite
//   one.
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

// The hard input bounds (enforced sides, margins applied; infinite where
// none or soft), and the clip.
template <int kNu>
struct InputBox {
  using Input = Eigen::Matrix<double, kNu, 1>;
  Input lo = Input::Constant(-INFINITY), hi = Input::Constant(INFINITY);

  template <class Problem>
  static InputBox Of(const OcpConstraints<Problem>& c) {
    InputBox box;
    for (int i = 0; i < kNu; ++i) {
      const InequalityBound& b = c.input()[i];
      if (b.active() && !b.soft) {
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
    return Clip(u);
  }
};

}  // namespace nmpc

#endif  // NMPC_OCP_SAFE_COMMAND_H_
