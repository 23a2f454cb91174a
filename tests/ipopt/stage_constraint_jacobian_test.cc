// The Jacobian of the user's stage constraints that IpoptNmpc hands to Ipopt
// (ipopt_nmpc.h, IpoptNmpc::Problem::Constraints: dc/dU = dg/dx S_j + dg/du),
// checked against central finite differences of the same problem's c(U).
//
// What is checked against what:
//  * The dense Jacobian written by Problem::Constraints(U, &c, &J), the
//    matrix the TNLP adapter (lib/src/ipopt/ipopt_solver.cc, eval_jac_g)
//    copies row by row to Ipopt, against central differences
//    (c(U + h e_i) - c(U - h e_i)) / 2h of Problem::Constraints(U, &c,
//    nullptr) (the double path of the user's functor, no Jets), column by
//    column, at several random plans U, the gravity plan and the solved plan.
//  * The values c(U) against an independent roll-out of the nominal model
//    (Discretize, the controller's discretization) with the functors called
//    directly on doubles: row block j is g(x_{k+j+1}, u_{k+j}), so a stage
//    shifted by one would be found here (finite differences of a wrongly
//    indexed c would still agree with its Jacobian).
//  * Causality: rows of stage j are exactly zero in the columns of u_i, i > j.
//  * The cached prediction: the Jacobian after a value-only Evaluate at the
//    same U (Ipopt's eval_f then eval_jac_g) and after a full Evaluate equals
//    the one from a fresh prediction.
//
// Tolerance. h_i = 1e-6 max(1, |U_i|) (relative step). Central differences
// have truncation error h^2 |c'''| / 6 and rounding error ~ eps |c| / h. Here
// |U| <= 25 N m (h <= 2.5e-5), |c| = O(1) and rows of dc/dU as small as
// O(1e-2), so rounding dominates: about 1e-10 / 1e-2 = 1e-8 of a row's scale
// (measured 2.2e-8; it grows as 1/h: 2e-9 at 1e-5, 3e-7 at 1e-7, and is
// 2e-10 at h = 1e-4, where truncation is still negligible). The
// test asks |J - J_fd| <= 1e-6 s_r per entry, s_r = max |J| of that row,
// floored at 1e-2 max |J| (RowScaledError). A Jacobian with one entry
// changed by 1e-3 must fail the same comparison (the tolerance is tight).
//
// IpoptNmpc::Problem is a private member type. It is reached without a
// friend or a change to the library through the rule that access checking
// does not apply to the names in an explicit instantiation
// ([temp.spec.general]/6 in C++20, [temp.explicit]/12 in C++17): the
// instantiation below stores &IpoptNmpc<TwoLinkArm>::problem_ in a friend
// function, and the test then uses the controller's own problem object.
#include "nmpc/ipopt/ipopt_nmpc.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "nmpc/model/integrator.h"
#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace {

// The private-member access described above.
template <class Tag, auto kMember>
struct PrivateMember {
  friend constexpr auto Get(Tag) { return kMember; }
};
struct ProblemOf {
  friend constexpr auto Get(ProblemOf);
};
template struct PrivateMember<ProblemOf, &IpoptNmpc<TwoLinkArm>::problem_>;

// The example's constraint (ipopt_nmpc.h, docs/ipopt.md): g = (dq1, dq2).
struct JointRates {
  template <typename T>
  void operator()(const T* x, const T* u, T* g) const {
    (void)u;
    g[0] = x[2];
    g[1] = x[3];
  }
};
// Nonlinear in q and dq together, and in u.
struct Mixed {
  template <typename T>
  void operator()(const T* x, const T* u, T* g) const {
    using std::cos;
    using std::sin;
    using std::tanh;
    g[0] = sin(x[0] + x[1]) * x[2] * x[3] + cos(x[0]) * x[3] * x[3];
    g[1] = x[2] * cos(x[1]) + tanh(x[1] * x[2]) + 0.01 * u[0] * u[1];
  }
};
// One value: a power-like product of positions and rates.
struct Power {
  template <typename T>
  void operator()(const T* x, const T* u, T* g) const {
    (void)u;
    g[0] = x[0] * x[2] + x[1] * x[3] * x[1];
  }
};
constexpr int kPerStage = 2 + 2 + 1;

// A smooth forward correction with an exact Jacobian, affine in (x, u), so
// that the constraint Jacobian's chain through a learned model is covered.
class AffineCorrection : public VelocityCorrection<TwoLinkArm> {
 public:
  AffineCorrection() {
    j_ << 0.010, -0.020, 0.003, 0.001, 0.0020, -0.0010,  //
        -0.005, 0.015, -0.002, 0.004, 0.0005, 0.0030;
  }
  bool Evaluate(const State& x, const Joints& u, Joints* eta, Jacobian* jac) const override {
    Eigen::Matrix<double, 6, 1> xu;
    xu << x, u;
    *eta = j_ * xu;
    if (jac != nullptr) *jac = j_;
    return true;
  }

 private:
  Jacobian j_;
};

ReferencePreview<TwoLinkArm> Preview(double t) {
  ReferencePreview<TwoLinkArm> preview(11);
  for (int j = 0; j <= 10; ++j) preview[j] = PaperReference().Sample(t + 0.01 * j);
  return preview;
}

// Max over entries of |A - B| / s_r, s_r = max(max |A| of row r, 1e-2 max |A|):
// relative to each row's own scale, but not below a hundredth of the whole
// matrix's (a row can vanish: at rest, d(dq1 dq2)/dU = 0).
double RowScaledError(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  const double floor = 1e-2 * A.cwiseAbs().maxCoeff();
  double worst = 0.0;
  for (int r = 0; r < A.rows(); ++r) {
    const double s = std::max(A.row(r).cwiseAbs().maxCoeff(), floor);
    worst = std::max(worst, (A.row(r) - B.row(r)).cwiseAbs().maxCoeff() / s);
  }
  return worst;
}

constexpr double kRelativeStep = 1e-6;
constexpr double kTolerance = 1e-6;

// Central differences of U -> c(U), the problem's value-only path.
Eigen::MatrixXd CentralDifferences(BoxConstrainedProblem* problem, const Eigen::VectorXd& U,
                                   int m) {
  Eigen::MatrixXd J(m, U.size());
  Eigen::VectorXd cp(m), cm(m), Up = U;
  for (int i = 0; i < U.size(); ++i) {
    const double h = kRelativeStep * std::max(1.0, std::abs(U[i]));
    Up[i] = U[i] + h;
    const double hp = Up[i] - U[i];  // the steps actually taken
    EXPECT_TRUE(problem->Constraints(Up, &cp, nullptr));
    Up[i] = U[i] - h;
    const double hm = U[i] - Up[i];
    EXPECT_TRUE(problem->Constraints(Up, &cm, nullptr));
    Up[i] = U[i];
    J.col(i) = (cp - cm) / (hp + hm);
  }
  return J;
}

// c(U) by an independent roll-out of the nominal model.
Eigen::VectorXd RolledOutConstraints(const TwoLinkArm& nominal, const Discretization& d,
                                     const Eigen::Vector4d& x0, const Eigen::VectorXd& U,
                                     const VelocityCorrection<TwoLinkArm>* forward) {
  const int p = static_cast<int>(U.size()) / 2;
  Eigen::VectorXd c(kPerStage * p);
  Eigen::Vector4d x = x0, next;
  for (int j = 0; j < p; ++j) {
    const Eigen::Vector2d u = U.segment<2>(2 * j);
    EXPECT_TRUE(Discretize(nominal, d, x.data(), u.data(), next.data()));
    if (forward != nullptr) {
      Eigen::Vector2d eta;
      EXPECT_TRUE(forward->Evaluate(x, u, &eta, nullptr));
      next.tail<2>() += eta;
    }
    x = next;
    double* g = c.data() + kPerStage * j;
    JointRates()(x.data(), u.data(), g);
    Mixed()(x.data(), u.data(), g + 2);
    Power()(x.data(), u.data(), g + 4);
  }
  return c;
}

struct Measured {
  double worst_error = 0.0;  // max RowScaledError(J, J_fd) over the plans
  int plans = 0;
};

// All the checks of the header comment at one plan U.
void CheckAt(const char* what, BoxConstrainedProblem* problem, const TwoLinkArm& nominal,
             const IpoptNmpcOptions& o, const Eigen::Vector4d& x, const Eigen::VectorXd& U,
             const VelocityCorrection<TwoLinkArm>* forward, Measured* measured) {
  SCOPED_TRACE(what);
  const int m = problem->constraint_count(), n = static_cast<int>(U.size()), p = n / 2;
  ASSERT_EQ(m, kPerStage * p);
  // As Ipopt asks: the value alone first (eval_f), then the Jacobian.
  double f = 0.0;
  ASSERT_TRUE(problem->Evaluate(U, &f, nullptr, nullptr));
  Eigen::VectorXd c(m), c0(m);
  Eigen::MatrixXd J = Eigen::MatrixXd::Constant(m, n, NAN);  // every entry must be written
  ASSERT_TRUE(problem->Constraints(U, &c, &J));
  ASSERT_TRUE(J.allFinite());

  // Values: the Jet path, the double path and the independent roll-out.
  ASSERT_TRUE(problem->Constraints(U, &c0, nullptr));
  const Eigen::VectorXd rolled = RolledOutConstraints(nominal, o.discretization, x, U, forward);
  EXPECT_LT((c - c0).cwiseAbs().maxCoeff(), 1e-13 * (1.0 + c0.cwiseAbs().maxCoeff()));
  EXPECT_LT((c0 - rolled).cwiseAbs().maxCoeff(), 1e-10 * (1.0 + rolled.cwiseAbs().maxCoeff()))
      << "c(U)    " << c0.transpose() << "\nroll-out " << rolled.transpose();

  // Causality: stage j (rows kPerStage j ..) does not depend on u_i, i > j.
  for (int j = 0; j < p; ++j) {
    const int later = n - 2 * (j + 1);
    if (later > 0) {
      EXPECT_EQ(J.block(kPerStage * j, 2 * (j + 1), kPerStage, later).cwiseAbs().maxCoeff(), 0.0)
          << "stage " << j;
    }
  }

  // Central differences, and the same comparison on a Jacobian with one
  // entry off by 1e-3 (in a late stage's row, an early input's column).
  const Eigen::MatrixXd fd = CentralDifferences(problem, U, m);
  const double error = RowScaledError(J, fd);
  EXPECT_LE(error, kTolerance) << "J    =\n" << J << "\nJ_fd =\n" << fd;
  Eigen::MatrixXd off = J;
  off(kPerStage * (p - 1) + 2, 1) += 1e-3;
  EXPECT_GT(RowScaledError(off, fd), kTolerance) << "the tolerance does not see a 1e-3 error";
  measured->worst_error = std::max(measured->worst_error, error);
  ++measured->plans;

  // The cached prediction: after the finite differences moved it, a full
  // Evaluate (gradient and Gauss-Newton Hessian) and then the Jacobian at U.
  Eigen::VectorXd g(n);
  Eigen::MatrixXd H(n, n);
  ASSERT_TRUE(problem->Evaluate(U, &f, &g, &H));
  Eigen::MatrixXd J2(m, n);
  ASSERT_TRUE(problem->Constraints(U, &c0, &J2));
  EXPECT_EQ(J2, J);
  EXPECT_EQ(c0, c);
}

void RunChecks(std::shared_ptr<const VelocityCorrection<TwoLinkArm>> forward) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  IpoptNmpcOptions o;
  o.torque_limit = Eigen::Vector2d(25, 7);
  IpoptNmpc<TwoLinkArm> controller(nominal, o, forward);
  controller.AddStageConstraint<2>(JointRates(), Eigen::Vector2d(-1.5, -1.5),
                                   Eigen::Vector2d(1.5, 1.5));
  controller.AddStageConstraint<2>(Mixed(), Eigen::Vector2d(-2.0, -3.0), Eigen::Vector2d(2.0, 3.0));
  controller.AddStageConstraint<1>(Power(), Eigen::Matrix<double, 1, 1>(-INFINITY),
                                   Eigen::Matrix<double, 1, 1>(1.0));
  auto& problem = controller.*Get(ProblemOf{});  // IpoptNmpc<TwoLinkArm>::Problem&
  const int n = 2 * o.horizon;

  std::mt19937 rng(20240611);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Measured measured;
  for (int trial = 0; trial < 6; ++trial) {
    // A state like the scenario's (positions within the reference's range,
    // rates up to 2 rad/s), an integral state and a random plan within the
    // torque box (|u1| <= 25, |u2| <= 7).
    const Eigen::Vector4d x(0.8 * unit(rng), 0.6 * unit(rng), 2.0 * unit(rng), 2.0 * unit(rng));
    const Eigen::Vector2d zeta(0.5 * unit(rng), 0.5 * unit(rng));
    const auto preview = Preview(0.37 * trial);
    Eigen::VectorXd U(n);
    for (int j = 0; j < o.horizon; ++j) U.segment<2>(2 * j) << 25.0 * unit(rng), 7.0 * unit(rng);
    problem.Bind(&x, &zeta, &preview);
    CheckAt("random plan", &problem, nominal, o, x, U, forward.get(), &measured);
  }

  // The gravity plan from the scenario's start, and the plan Ipopt solves
  // there (constraints active: the start is at rest far from the reference).
  const Eigen::Vector4d x0 = PaperLoopOptions().x0;
  const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
  const auto preview = Preview(0.0);
  Eigen::VectorXd gravity(n);
  for (int j = 0; j < o.horizon; ++j) {
    gravity.segment<2>(2 * j) = nominal.Gravity<double>(x0.head<2>()).cwiseMax(-o.torque_limit)
                                    .cwiseMin(o.torque_limit);
  }
  problem.Bind(&x0, &zero, &preview);
  CheckAt("gravity plan", &problem, nominal, o, x0, gravity, forward.get(), &measured);

  Eigen::Vector2d tau;
  const StepSummary s = controller.Step(x0, preview, &tau);
  ASSERT_EQ(s.status, Status::kConverged) << s.message;
  const Eigen::VectorXd solved = controller.plan();
  problem.Bind(&x0, &zero, &preview);  // Step bound its own arguments
  CheckAt("solved plan", &problem, nominal, o, x0, solved, forward.get(), &measured);
  Eigen::VectorXd c(kPerStage * o.horizon);
  ASSERT_TRUE(problem.Constraints(solved, &c, nullptr));
  Eigen::VectorXd lower(c.size()), upper(c.size());
  problem.ConstraintBounds(&lower, &upper);
  const double active =
      std::min((c - lower).minCoeff(), (upper - c).minCoeff());  // >= 0 up to Ipopt's tolerance
  EXPECT_GT(active, -1e-6);
  EXPECT_LT(active, 1e-6) << "no constraint active at the solution";

  std::printf("[%s] %d plans: max row-scaled |J - J_fd| = %.3g (tolerance %.0e)\n",
              forward ? "with correction" : "nominal", measured.plans, measured.worst_error,
              kTolerance);
}

TEST(StageConstraintJacobian, MatchesCentralDifferencesOfTheConstraints) { RunChecks(nullptr); }

TEST(StageConstraintJacobian, MatchesCentralDifferencesWithAForwardCorrection) {
  RunChecks(std::make_shared<AffineCorrection>());
}

}  // namespace
}  // namespace nmpc
