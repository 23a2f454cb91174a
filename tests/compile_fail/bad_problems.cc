// Problems that do not fit the optimal-control layer (ocp/problem.h), one
// per CASE, each compiled alone by expect_compile_error.cmake, which checks
// that the compiler stops with the static_assert naming what is missing.
#include "nmpc/ocp/sqp_solver.h"

struct Base {
  static constexpr int kNx = 2, kNu = 1, kNr = 1;
  template <typename T>
  bool Residual(const T* x, const T*, const double*, T* r) const {
    r[0] = x[0];
    return true;
  }
  template <typename T>
  bool Dynamics(const T* x, const T* u, const double*, T* x_next) const {
    x_next[0] = x[0] + x[1];
    x_next[1] = x[1] + u[0];
    return true;
  }
};

#if CASE == 1  // no kNr
struct Bad {
  static constexpr int kNx = 2, kNu = 1;
};
#elif CASE == 2  // Dynamics for double only: the Jets cannot call it
struct Bad : Base {
  bool Dynamics(const double* x, const double* u, const double*, double* x_next) const {
    x_next[0] = x[0] + x[1];
    x_next[1] = x[1] + u[0];
    return true;
  }
};
#elif CASE == 3  // kNh declared, no PathConstraint
struct Bad : Base {
  static constexpr int kNh = 1;
};
#elif CASE == 4  // Residual without the parameter argument
struct Bad {
  static constexpr int kNx = 2, kNu = 1, kNr = 1;
  template <typename T>
  bool Residual(const T* x, const T*, T* r) const {
    r[0] = x[0];
    return true;
  }
  template <typename T>
  bool Dynamics(const T* x, const T* u, const double*, T* x_next) const {
    return Base{}.Dynamics(x, u, nullptr, x_next);
  }
};
#elif CASE == 5  // kNrN declared, no TerminalResidual
struct Bad : Base {
  static constexpr int kNrN = 2;
};
#elif CASE == 6  // double-only functors with both Jacobians: the SQP runs no Jets, compiles
struct Bad {
  static constexpr int kNx = 2, kNu = 1, kNr = 1;
  bool Dynamics(const double* x, const double* u, const double*, double* x_next) const {
    x_next[0] = x[0] + x[1];
    x_next[1] = x[1] + u[0];
    return true;
  }
  bool DynamicsJacobian(const double* x, const double* u, const double* p, double* x_next,
                        double* A, double* B) const {
    A[0] = 1.0, A[1] = 0.0, A[2] = 1.0, A[3] = 1.0;  // column-major
    B[0] = 0.0, B[1] = 1.0;
    return Dynamics(x, u, p, x_next);
  }
  bool Residual(const double* x, const double*, const double*, double* r) const {
    r[0] = x[0];
    return true;
  }
  bool ResidualJacobian(const double* x, const double* u, const double* p, double* r,
                        double* Jx, double* Ju) const {
    Jx[0] = 1.0, Jx[1] = 0.0, Ju[0] = 0.0;
    return Residual(x, u, p, r);
  }
};
#else  // CASE 0: the base problem compiles (the driver's own check)
using Bad = Base;
#endif

int main() {
  nmpc::SqpOptions o;
  nmpc::SqpSolver<Bad> solver(Bad{}, nmpc::OcpConstraints<Bad>{}, o);
  // Every solve path: converged and real-time.
  solver.Solve(Eigen::Vector2d::Zero());
  solver.Prepare();
  solver.Feedback(Eigen::Vector2d::Zero());
  return solver.horizon() > 0 ? 0 : 1;
}
