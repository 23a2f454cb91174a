#include "nmpc/control/gauss_newton_nmpc.h"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "nmpc/check/jacobian_check.h"
#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace {

using Nmpc = GaussNewtonNmpc<TwoLinkArm>;

ReferencePreview<TwoLinkArm> Preview(double t, int p) {
  ReferencePreview<TwoLinkArm> preview(p + 1);
  const SinusoidReference<TwoLinkArm> ref = PaperReference();
  for (int j = 0; j <= p; ++j) preview[j] = ref.Sample(t + j * 0.01);
  return preview;
}

TEST(GaussNewtonNmpc, CondensedSensitivityMatchesCentralDifferences) {
  Nmpc nmpc(TwoLinkArm(TwoLinkArmParameters().Scaled(0.2)), GaussNewtonNmpcOptions{});
  const Eigen::Vector4d x(0.5, -0.2, 0.7, -1.1);
  const Eigen::Vector2d zeta(0.3, -0.1);
  const auto preview = Preview(1.0, 10);
  Eigen::VectorXd U(20);
  for (int i = 0; i < 20; ++i) U[i] = 10.0 * std::sin(0.7 * i) + (i % 2 ? 2.0 : 15.0);
  Eigen::VectorXd r(80);
  Eigen::MatrixXd J(80, 20);
  ASSERT_TRUE(nmpc.Residual(x, zeta, preview, U, &r, &J));
  const VectorFunction f = [&](const Eigen::VectorXd& u, Eigen::VectorXd* out) {
    out->resize(80);
    return nmpc.Residual(x, zeta, preview, u, out, nullptr);
  };
  Eigen::MatrixXd fd;
  ASSERT_TRUE(CentralDifference(f, U, 80, &fd));
  const JacobianComparison c = CompareJacobians(J, fd);
  EXPECT_LT(c.max_rel_err, 1e-6) << "worst (" << c.worst_row << ", " << c.worst_col << ")";
  // Causality: u_j does not move z_{j'} for j' <= j.
  EXPECT_EQ(J.block(0, 2, 6, 18).cwiseAbs().maxCoeff(), 0.0);
}

TEST(GaussNewtonNmpc, EveryIterationDecreasesTheCost) {
  GaussNewtonNmpcOptions o;
  o.max_iterations = 1;
  Nmpc nmpc(TwoLinkArm(TwoLinkArmParameters().Scaled(0.3)), o);
  ClosedLoopOptions<TwoLinkArm> lo = PaperLoopOptions();
  Eigen::Vector4d x = lo.x0;
  Eigen::VectorXd r(80);
  Eigen::Vector2d tau;
  const TwoLinkArm plant;
  const Discretization plant_d{0.01, 10, IntegrationMethod::kRk4};
  int checked = 0;
  for (int k = 0; k < 200; ++k) {
    const auto preview = Preview(0.01 * k, 10);
    double before = INFINITY;
    if (nmpc.has_warm_start()) {
      ASSERT_TRUE(nmpc.Residual(x, nmpc.integral_state(), preview, nmpc.warm_start(), &r,
                                nullptr));
      before = r.squaredNorm();
    }
    const StepSummary s = nmpc.Step(x, preview, &tau);
    ASSERT_FALSE(IsFailure(s.status));
    if (std::isfinite(before)) {
      EXPECT_LE(s.cost, before) << "step " << k;
      ++checked;
    }
    Eigen::Vector4d next;
    ASSERT_TRUE(Discretize(plant, plant_d, x.data(), tau.data(), next.data()));
    x = next;
  }
  EXPECT_EQ(checked, 199);
}

TEST(GaussNewtonNmpc, ConvergedPlanSatisfiesTheFirstOrderCondition) {
  Nmpc nmpc(TwoLinkArm(TwoLinkArmParameters().Scaled(0.1)), GaussNewtonNmpcOptions{});
  const Eigen::Vector4d x(0.9, 0.1, -0.5, 0.4);
  const auto preview = Preview(2.0, 10);
  Eigen::Vector2d tau;
  const Eigen::Vector2d zeta = nmpc.integral_state();
  const StepSummary s = nmpc.Step(x, preview, &tau);
  ASSERT_EQ(s.status, Status::kConverged) << s.message;
  EXPECT_GT(s.iterations, 1);
  Eigen::VectorXd r(80);
  Eigen::MatrixXd J(80, 20);
  // Gradient at the start (gravity compensation) and at the solution.
  Eigen::VectorXd U0(20);
  const Eigen::Vector2d g = TwoLinkArm(TwoLinkArmParameters().Scaled(0.1)).Gravity(
      Eigen::Vector2d(x.head<2>()));
  for (int j = 0; j < 10; ++j) U0.segment<2>(2 * j) = g;
  ASSERT_TRUE(nmpc.Residual(x, zeta, preview, U0, &r, &J));
  const double g0 = (2.0 * J.transpose() * r).cwiseAbs().maxCoeff();
  ASSERT_TRUE(nmpc.Residual(x, zeta, preview, nmpc.plan(), &r, &J));
  const double g1 = (2.0 * J.transpose() * r).cwiseAbs().maxCoeff();
  EXPECT_LT(g1, 1e-7 * g0) << "gradient " << g0 << " -> " << g1;
  EXPECT_NEAR(r.squaredNorm(), s.cost, 1e-9 * s.cost);
  EXPECT_EQ(tau, nmpc.plan().head<2>());
}

TEST(GaussNewtonNmpc, TighterToleranceDoesNotChangeTheClosedLoop) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  GaussNewtonNmpcOptions o;
  Nmpc loose(nominal, o);
  o.step_tolerance /= 100.0;
  Nmpc tight(nominal, o);
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), PaperLoopOptions());
  const Eigen::Vector2d a = loop.Run(&loose).rmse;
  const auto& run = loop.Run(&tight);
  EXPECT_LT((run.rmse - a).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(run.failures, 0);
}

TEST(GaussNewtonNmpc, BadInputAndOptions) {
  Nmpc nmpc(TwoLinkArm(), GaussNewtonNmpcOptions{});
  auto preview = Preview(0.0, 10);
  Eigen::Vector2d tau;
  const Eigen::Vector4d good(0.7, 0.0, 0.0, 0.0);
  ASSERT_FALSE(IsFailure(nmpc.Step(good, preview, &tau).status));
  const Eigen::Vector2d previous = tau;
  Eigen::Vector4d x = good;
  x[3] = NAN;
  StepSummary s = nmpc.Step(x, preview, &tau);
  EXPECT_EQ(s.status, Status::kInvalidInput);
  EXPECT_EQ(tau, previous);  // fallback: the previous command
  preview[10].q[0] = INFINITY;
  s = nmpc.Step(good, preview, &tau);
  EXPECT_EQ(s.status, Status::kInvalidInput);
  EXPECT_TRUE(tau.allFinite());

  struct Case {
    void (*edit)(GaussNewtonNmpcOptions*);
    const char* name;
  };
  const Case cases[] = {
      {[](GaussNewtonNmpcOptions* o) { o->horizon = 0; }, "horizon"},
      {[](GaussNewtonNmpcOptions* o) { o->max_iterations = 0; }, "max_iterations"},
      {[](GaussNewtonNmpcOptions* o) { o->step_tolerance = 0; }, "step_tolerance"},
      {[](GaussNewtonNmpcOptions* o) { o->armijo = 0.7; }, "armijo"},
      {[](GaussNewtonNmpcOptions* o) { o->discretization.dt = 0; }, "dt"},
      {[](GaussNewtonNmpcOptions* o) { o->weights.state[2] = -1; }, "Q(2)"},
      {[](GaussNewtonNmpcOptions* o) { o->weights.input[0] = 0; }, "R(0)"},
  };
  for (const Case& c : cases) {
    GaussNewtonNmpcOptions o;
    c.edit(&o);
    try {
      Nmpc bad(TwoLinkArm(), o);
      ADD_FAILURE() << c.name << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(c.name), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace nmpc
