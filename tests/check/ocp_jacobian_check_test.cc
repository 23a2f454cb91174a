// CheckOcpJacobians finds a wrong hand-written Jacobian and passes the Jets.
#include "nmpc/check/ocp_jacobian_check.h"

#include <gtest/gtest.h>

namespace nmpc {
namespace {

// x+ = (x0 + h x1, x1 + h (u - sin x0)); r = (x, u); h = cos(x0) u in a path row.
struct Toy {
  static constexpr int kNx = 2, kNu = 1, kNr = 3, kNrN = 2, kNh = 1;
  double wrong = 0.0;  // added to dx1+/dx0 in DynamicsJacobian
  template <typename T>
  bool Dynamics(const T* x, const T* u, const double*, T* xn) const {
    using std::sin;
    xn[0] = x[0] + 0.1 * x[1];
    xn[1] = x[1] + 0.1 * (u[0] - sin(x[0]));
    return true;
  }
  bool DynamicsJacobian(const double* x, const double* u, const double* p, double* xn, double* A,
                        double* B) const {
    Dynamics(x, u, p, xn);
    // Column-major 2 x 2 and 2 x 1.
    A[0] = 1.0;
    A[1] = -0.1 * std::cos(x[0]) + wrong;
    A[2] = 0.1;
    A[3] = 1.0;
    B[0] = 0.0;
    B[1] = 0.1;
    return true;
  }
  template <typename T>
  bool Residual(const T* x, const T* u, const double*, T* r) const {
    r[0] = x[0] * x[1];
    r[1] = x[1];
    r[2] = u[0] * u[0];
    return true;
  }
  template <typename T>
  bool TerminalResidual(const T* x, const double*, T* r) const {
    using std::exp;
    r[0] = exp(x[0]);
    r[1] = x[1];
    return true;
  }
  template <typename T>
  bool PathConstraint(const T* x, const T* u, const double*, T* h) const {
    using std::cos;
    h[0] = cos(x[0]) * u[0];
    return true;
  }
};

double Worst(const std::vector<OcpJacobianEntry>& entries, const std::string& name) {
  for (const auto& e : entries) {
    if (e.name == name) return e.cmp.max_rel_err;
  }
  ADD_FAILURE() << "no entry " << name;
  return INFINITY;
}

TEST(OcpJacobianCheck, PassesJetsAndFindsAWrongAnalyticJacobian) {
  const Eigen::Vector2d x(0.7, -0.4);
  const Eigen::Matrix<double, 1, 1> u(1.3);
  const auto good = CheckOcpJacobians(Toy{}, x, u, {});
  // dynamics, residual, path, jet-vs-analytic (x, u and value), terminal
  EXPECT_EQ(good.size(), 10u);
  for (const auto& e : good) EXPECT_LT(e.cmp.max_rel_err, 1e-8) << e.name;
  Toy bad;
  bad.wrong = 1e-3;
  const auto entries = CheckOcpJacobians(bad, x, u, {});
  EXPECT_GT(Worst(entries, "dynamics_x"), 5e-4);
  EXPECT_GT(Worst(entries, "dynamics_jet_vs_analytic_x"), 5e-4);
  EXPECT_LT(Worst(entries, "dynamics_u"), 1e-8);
  EXPECT_LT(Worst(entries, "residual_x"), 1e-8);
}

// The same problem with the residual's Jacobian by hand and no path row:
// the evaluator then runs no Jets for a stage, and the check compares the
// hand-written residual Jacobian with the Jets and with differences.
struct ToyWithResidualJacobian : Toy {
  static constexpr int kNh = 0;
  double wrong_r = 0.0;      // added to dr0/dx0
  double wrong_value = 0.0;  // added to r1
  bool ResidualJacobian(const double* x, const double* u, const double* p, double* r, double* Jx,
                        double* Ju) const {
    if (!Residual(x, u, p, r)) return false;
    r[1] += wrong_value;
    // Column-major 3 x 2 and 3 x 1.
    Jx[0] = x[1] + wrong_r;
    Jx[1] = 0.0;
    Jx[2] = 0.0;
    Jx[3] = x[0];
    Jx[4] = 1.0;
    Jx[5] = 0.0;
    Ju[0] = 0.0;
    Ju[1] = 0.0;
    Ju[2] = 2.0 * u[0];
    return true;
  }
};

TEST(OcpJacobianCheck, FindsAWrongResidualJacobian) {
  static_assert(OcpTraits<ToyWithResidualJacobian>::kHasResidualJacobian);
  const Eigen::Vector2d x(0.7, -0.4);
  const Eigen::Matrix<double, 1, 1> u(1.3);
  const auto good = CheckOcpJacobians(ToyWithResidualJacobian{}, x, u, {});
  // dynamics, residual, both jet-vs-analytic (x and u each, and value), terminal
  EXPECT_EQ(good.size(), 11u);
  for (const auto& e : good) EXPECT_LT(e.cmp.max_rel_err, 1e-8) << e.name;
  EXPECT_LT(Worst(good, "residual_jet_vs_analytic_value"), 1e-8);
  ToyWithResidualJacobian off;
  off.wrong_value = 1e-3;
  EXPECT_GT(Worst(CheckOcpJacobians(off, x, u, {}), "residual_jet_vs_analytic_value"), 5e-4);
  ToyWithResidualJacobian bad;
  bad.wrong_r = 1e-3;
  const auto entries = CheckOcpJacobians(bad, x, u, {});
  EXPECT_GT(Worst(entries, "residual_x"), 5e-4);
  EXPECT_GT(Worst(entries, "residual_jet_vs_analytic_x"), 5e-4);
  EXPECT_LT(Worst(entries, "residual_u"), 1e-8);
  EXPECT_LT(Worst(entries, "dynamics_x"), 1e-8);
}

// Both hooks and a path row: the evaluator seeds Jets for the path row only.
struct ToyWithResidualJacobianAndPath : ToyWithResidualJacobian {
  static constexpr int kNh = 1;
};

TEST(OcpJacobianCheck, ResidualJacobianBesideAPathRow) {
  const Eigen::Vector2d x(0.7, -0.4);
  const Eigen::Matrix<double, 1, 1> u(1.3);
  const auto good = CheckOcpJacobians(ToyWithResidualJacobianAndPath{}, x, u, {});
  EXPECT_EQ(good.size(), 13u);  // the above and path_x, path_u
  for (const auto& e : good) EXPECT_LT(e.cmp.max_rel_err, 1e-8) << e.name;
  EXPECT_LT(Worst(good, "path_x"), 1e-8);
  ToyWithResidualJacobianAndPath bad;
  bad.wrong_r = 1e-3;
  EXPECT_GT(Worst(CheckOcpJacobians(bad, x, u, {}), "residual_x"), 5e-4);
}

// A residual declared linear (kConstantResidualJacobian): the check
// compares its Jacobian at a second point, and catches Toy's nonlinear
// residual declared so.
struct LinearResidualToy : Toy {
  static constexpr bool kConstantResidualJacobian = true;
  template <typename T>
  bool Residual(const T* x, const T* u, const double*, T* r) const {
    r[0] = T(2.0) * x[0] - x[1];
    r[1] = x[1];
    r[2] = T(0.5) * u[0];
    return true;
  }
};
struct ClaimsAConstantJacobian : Toy {
  static constexpr bool kConstantResidualJacobian = true;
};

TEST(OcpJacobianCheck, ChecksAClaimedConstantResidualJacobian) {
  static_assert(OcpTraits<LinearResidualToy>::kConstantResidualJacobian);
  static_assert(!OcpTraits<Toy>::kConstantResidualJacobian);
  const Eigen::Vector2d x(0.7, -0.4);
  const Eigen::Matrix<double, 1, 1> u(1.3);
  const auto good = CheckOcpJacobians(LinearResidualToy{}, x, u, {});
  EXPECT_EQ(good.size(), 11u);  // Toy's and residual_jacobian_constant
  for (const auto& e : good) EXPECT_LT(e.cmp.max_rel_err, 1e-8) << e.name;
  EXPECT_EQ(Worst(good, "residual_jacobian_constant"), 0.0);
  const auto bad = CheckOcpJacobians(ClaimsAConstantJacobian{}, x, u, {});
  EXPECT_GT(Worst(bad, "residual_jacobian_constant"), 0.1);
  EXPECT_LT(Worst(bad, "residual_x"), 1e-8);  // its Jets are right at the point
}

}  // namespace
}  // namespace nmpc
