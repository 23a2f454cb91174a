#include "nmpc/control/gauss_newton_nmpc.h"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <stdexcept>

#include <Eigen/QR>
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

// One Gauss-Newton iteration a step, in closed loop: the cost it reaches
// is the one the linearised model predicts, |r + J dU|^2 with dU the
// least-squares step, computed here with a plain dense QR from the
// residual and Jacobian at the warm start. A wrong Jacobian, step or
// cost in the controller would leave the actual cost far from the model's.
TEST(GaussNewtonNmpc, OneIterationReachesTheLinearisedModelsCost) {
  GaussNewtonNmpcOptions o;
  o.max_iterations = 1;
  Nmpc nmpc(TwoLinkArm(TwoLinkArmParameters().Scaled(0.3)), o);
  ClosedLoopOptions<TwoLinkArm> lo = PaperLoopOptions();
  Eigen::Vector4d x = lo.x0;
  Eigen::VectorXd r(80);
  Eigen::MatrixXd J(80, 20);
  Eigen::Vector2d tau;
  const TwoLinkArm plant;
  const Discretization plant_d{0.01, 10, IntegrationMethod::kRk4};
  int checked = 0;
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    const auto preview = Preview(0.01 * k, 10);
    double before = NAN, model = NAN;
    if (nmpc.has_warm_start()) {
      ASSERT_TRUE(nmpc.Residual(x, nmpc.integral_state(), preview, nmpc.warm_start(), &r, &J));
      before = r.squaredNorm();
      const Eigen::VectorXd dU = J.colPivHouseholderQr().solve(-r);
      model = (r + J * dU).squaredNorm();
    }
    const StepSummary s = nmpc.Step(x, preview, &tau);
    ASSERT_FALSE(IsFailure(s.status));
    if (std::isfinite(before) && before - model > 1e-9 * before) {
      // Within 3 % of the predicted decrease (measured: 0.3 % at worst).
      const double miss = std::abs(s.cost - model) / (before - model);
      worst = std::max(worst, miss);
      EXPECT_LT(miss, 0.03) << "step " << k << ": cost " << s.cost << ", model " << model
                           << ", before " << before;
      ++checked;
    }
    Eigen::Vector4d next;
    ASSERT_TRUE(Discretize(plant, plant_d, x.data(), tau.data(), next.data()));
    x = next;
  }
  EXPECT_GT(checked, 150);
  std::printf("one GN iteration: worst miss of the model decrease %.3g over %d steps\n", worst,
              checked);
}

TEST(GaussNewtonNmpc, ConvergedPlanSatisfiesTheFirstOrderCondition) {
  Nmpc nmpc(TwoLinkArm(TwoLinkArmParameters().Scaled(0.1)), GaussNewtonNmpcOptions{});
  const Eigen::Vector4d x(0.9, 0.1, -0.5, 0.4);
  const auto preview = Preview(2.0, 10);
  Eigen::Vector2d tau;
  const Eigen::Vector2d zeta = nmpc.integral_state();
  const StepSummary s = nmpc.Step(x, preview, &tau);
  ASSERT_EQ(s.status, Status::kConverged) << s.message;
  EXPECT_GT(s.linearizations, 1);
  EXPECT_EQ(s.qp_iterations, 0);  // no limits: no box QP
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
      {[](GaussNewtonNmpcOptions* o) { o->cost_resolution = -1; }, "cost_resolution"},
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

GaussNewtonNmpcOptions RtiOptions(const Eigen::VectorXd& limit = {}) {
  GaussNewtonNmpcOptions o;
  o.real_time_iteration = true;
  o.torque_limit = limit;
  return o;
}

TEST(RealTimeIteration, IteratedOnAFixedProblemItReachesTheConvergedPlan) {
  // The paper scenario's first step, where the torque limits are active.
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  const Eigen::Vector4d x = PaperLoopOptions().x0;
  const auto preview = Preview(0.0, 10);
  for (const Eigen::VectorXd& limit : {Eigen::VectorXd(), Eigen::VectorXd(TorqueLimits())}) {
    GaussNewtonNmpcOptions o;
    o.torque_limit = limit;
    o.cost_resolution = 0.0;  // converged to the step tolerance alone
    Nmpc converged(nominal, o);
    Nmpc rti(nominal, RtiOptions(limit));
    EXPECT_EQ(rti.name(), "nmpc_rti");
    // The converged controller's first step has zeta = 0; so has the iteration.
    Eigen::Vector2d tau;
    ASSERT_EQ(converged.Step(x, preview, &tau).status, Status::kConverged);
    Eigen::VectorXd U = Eigen::VectorXd::Zero(20);
    double previous_change = INFINITY;
    for (int it = 0; it < 30; ++it) {
      const Eigen::VectorXd before = U;
      ASSERT_TRUE(rti.RealTimeIteration(x, Eigen::Vector2d::Zero(), preview, &U));
      previous_change = (U - before).cwiseAbs().maxCoeff();
    }
    EXPECT_LT(previous_change, 1e-9) << "limits " << limit.size();
    EXPECT_LT((U - converged.plan()).cwiseAbs().maxCoeff(), 1e-7) << "limits " << limit.size();
    if (limit.size() != 0) {
      EXPECT_LE(U.cwiseAbs().maxCoeff(), 25.0);
      EXPECT_GT(U.cwiseAbs().maxCoeff(), 25.0 - 1e-9);  // the limit is active here
    }
  }
}

// (No test that Prepare() + Feedback() equals Step(): Step is defined as
// exactly that call pair, so such a test could not fail. The split is
// checked against independent facts below: the feedback is affine in the
// measured state and, at the predicted state, is the linearisation there.)

TEST(RealTimeIteration, FeedbackIsAffineInTheMeasuredState) {
  // Prepared about the predicted state x^, the feedback phase is the
  // initial-value embedding: an affine function of the measured state, and
  // at x^ itself the step a linearisation at the measured state gives.
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  Nmpc warm(nominal, RtiOptions());
  const Eigen::Vector4d x(0.8, 0.1, 0.3, -0.2);
  Eigen::Vector2d tau;
  ASSERT_FALSE(IsFailure(warm.Step(x, Preview(0.0, 10), &tau).status));
  Nmpc unprepared = warm;
  const auto preview = Preview(0.01, 10);
  warm.Prepare(preview);
  AutoDiffDynamics<TwoLinkArm> dyn(nominal, Discretization{});
  Eigen::Vector4d x_hat;
  ASSERT_TRUE(dyn.Discrete(x, tau, &x_hat));
  const Eigen::Vector4d dx(1e-3, -2e-3, 3e-3, 1e-3);
  Eigen::Vector2d t0, t1, t2, t_direct;
  Nmpc a = warm, b = warm;
  ASSERT_FALSE(IsFailure(warm.Feedback(x_hat, preview, &t0).status));
  ASSERT_FALSE(IsFailure(a.Feedback(x_hat + dx, preview, &t1).status));
  ASSERT_FALSE(IsFailure(b.Feedback(x_hat + 2.0 * dx, preview, &t2).status));
  EXPECT_GT((t1 - t0).norm(), 1e-3);  // the measured state matters
  EXPECT_LT((t2 - t0 - 2.0 * (t1 - t0)).norm(), 1e-9 * (1.0 + t0.norm()));
  ASSERT_FALSE(IsFailure(unprepared.Feedback(x_hat, preview, &t_direct).status));
  EXPECT_LT((t_direct - t0).norm(), 1e-9 * t0.norm());
}

TEST(RealTimeIteration, TracksWithinHalfAPercentOfTheConvergedController) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.3));
  for (const std::string scenario : {"paper", "torque_limited"}) {
    ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), ScenarioLoopOptions(scenario));
    auto converged = MakeArmController("nmpc", nominal, nullptr, ScenarioTorqueLimit(scenario));
    auto rti = MakeArmController("nmpc_rti", nominal, nullptr, ScenarioTorqueLimit(scenario));
    const Eigen::Vector2d reference = loop.Run(converged.get()).rmse;
    const auto& run = loop.Run(rti.get());
    EXPECT_EQ(run.failures, 0);
    EXPECT_EQ(run.linearizations_mean, 1.0);
    for (int j = 0; j < 2; ++j) {
      EXPECT_LT(std::abs(run.rmse[j] - reference[j]), 0.005 * reference[j])
          << scenario << " joint " << j << ": " << run.rmse[j] << " vs " << reference[j];
    }
  }
}

TEST(RealTimeIteration, NonFiniteStateFallsBackAndRecovers) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  Nmpc rti(nominal, RtiOptions(TorqueLimits()));
  const Eigen::Vector4d good(0.7, 0.0, 0.0, 0.0);
  Eigen::Vector2d tau;
  ASSERT_FALSE(IsFailure(rti.Step(good, Preview(0.0, 10), &tau).status));
  const Eigen::Vector2d previous = tau;
  Eigen::Vector4d bad = good;
  bad[1] = NAN;
  rti.Prepare(Preview(0.01, 10));
  const StepSummary s = rti.Feedback(bad, Preview(0.01, 10), &tau);
  EXPECT_EQ(s.status, Status::kInvalidInput);
  EXPECT_EQ(tau, previous);
  // The next step starts cold at the measured state and succeeds.
  const StepSummary next = rti.Step(good, Preview(0.02, 10), &tau);
  EXPECT_FALSE(IsFailure(next.status)) << next.message;
  EXPECT_TRUE(tau.allFinite());
  EXPECT_LE(tau.cwiseAbs().maxCoeff(), 25.0);
}

}  // namespace
}  // namespace nmpc
