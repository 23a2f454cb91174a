// A small OCP with every kind of row, shared by the SQP tests and the
// no-allocation test.
#ifndef NMPC_TESTS_COMMON_PENDULUM_PROBLEM_H_
#define NMPC_TESTS_COMMON_PENDULUM_PROBLEM_H_

#include <cmath>

#include "nmpc/common/scalar.h"
#include "nmpc/model/pendulum.h"
#include "nmpc/ocp/problem.h"

namespace nmpc {

// A damped pendulum (q from the horizontal) tracking an angle p[0] given
// per stage, with a nonlinear path constraint h = u cos(q).
struct PendulumTracking {
  static constexpr int kNx = 2, kNu = 1, kNr = 3, kNrN = 2, kNp = 1, kNh = 1;
  DiscreteModel<Pendulum> model{Pendulum{}, {0.05, 1, IntegrationMethod::kRk4}};
  bool fail_above = false;  // Dynamics returns false when q > 2 (fault injection)

  template <typename T>
  bool Dynamics(const T* x, const T* u, const double*, T* x_next) const {
    if (fail_above && ValuePart(x[0]) > 2.0) return false;
    return model(x, u, x_next);
  }
  template <typename T>
  bool Residual(const T* x, const T* u, const double* p, T* r) const {
    r[0] = T(3.0) * (x[0] - T(p[0]));
    r[1] = T(0.5) * x[1];
    r[2] = T(0.3) * u[0];
    return true;
  }
  template <typename T>
  bool TerminalResidual(const T* x, const double* p, T* r) const {
    r[0] = T(10.0) * (x[0] - T(p[0]));
    r[1] = T(2.0) * x[1];
    return true;
  }
  template <typename T>
  bool PathConstraint(const T* x, const T* u, const double*, T* h) const {
    using std::cos;
    h[0] = u[0] * cos(x[0]);
    return true;
  }
};

}  // namespace nmpc

#endif  // NMPC_TESTS_COMMON_PENDULUM_PROBLEM_H_
