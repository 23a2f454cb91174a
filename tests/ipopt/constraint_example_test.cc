// The README's example of a constraint of one's own (section "Adding your
// own constraint"): the lines between the [example] markers are the
// README's, word for word (tests/apps/readme_example.cmake checks it).
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "nmpc/ipopt/ipopt_nmpc.h"
#include "nmpc/sim/paper_scenario.h"

namespace {

TEST(ConstraintExample, JointVelocityLimitHoldsOnThePaperScenario) {
  const nmpc::TwoLinkArm nominal(nmpc::TwoLinkArmParameters().Scaled(0.2));
  // [example]
  nmpc::IpoptNmpcOptions options;                  // the paper's tuning
  options.torque_limit = Eigen::Vector2d(25, 7);   // bounds on the torques
  nmpc::IpoptNmpc<nmpc::TwoLinkArm> controller(nominal, options);
  // |dq1|, |dq2| <= 1.5 rad/s at every predicted state: g(x, u) = (dq1, dq2),
  // written once for any scalar, so Jets give its Jacobian.
  controller.AddStageConstraint<2>(
      [](const auto* x, const auto* u, auto* g) {
        (void)u;
        g[0] = x[2];
        g[1] = x[3];
      },
      Eigen::Vector2d(-1.5, -1.5), Eigen::Vector2d(1.5, 1.5));
  // [example end]
  // The first 3 s (the transient and a period of the reference).
  nmpc::ClosedLoopOptions<nmpc::TwoLinkArm> lo = nmpc::ScenarioLoopOptions("torque_limited");
  lo.steps = 300;
  nmpc::ClosedLoop<nmpc::TwoLinkArm> loop(nmpc::TwoLinkArm(), nmpc::PaperReference(), lo);
  const auto& run = loop.Run(&controller);
  EXPECT_EQ(run.failures, 0);
  double max_rate = 0.0;
  for (const auto& s : run.steps) max_rate = std::max(max_rate, s.x.tail<2>().cwiseAbs().maxCoeff());
  // The reference asks for up to pi/3 rad/s and the transient for more
  // (without the limit: over 2 rad/s). With it the plant, 20 % lighter than
  // the model, stays close to 1.5 rad/s.
  EXPECT_LT(max_rate, 1.8);
  std::printf("max |dq| with the limit %.3f rad/s\n", max_rate);
  nmpc::IpoptNmpc<nmpc::TwoLinkArm> free(nominal, options);
  const double free_rate = [&] {
    double m = 0.0;
    for (const auto& s : loop.Run(&free).steps) m = std::max(m, s.x.tail<2>().cwiseAbs().maxCoeff());
    return m;
  }();
  std::printf("max |dq| without it %.3f rad/s\n", free_rate);
  EXPECT_GT(free_rate, 2.0);
}

TEST(ConstraintExample, PredictedStatesSatisfyTheConstraintAtTheSolution) {
  const nmpc::TwoLinkArm nominal(nmpc::TwoLinkArmParameters().Scaled(0.2));
  nmpc::IpoptNmpcOptions options;
  nmpc::IpoptNmpc<nmpc::TwoLinkArm> c(nominal, options);
  c.AddStageConstraint<1>([](const auto* x, const auto*, auto* g) { g[0] = x[2] + x[3]; },
                          Eigen::Matrix<double, 1, 1>(-0.5), Eigen::Matrix<double, 1, 1>(0.5));
  nmpc::ReferencePreview<nmpc::TwoLinkArm> preview(11);
  for (int j = 0; j <= 10; ++j) preview[j] = nmpc::PaperReference().Sample(0.01 * j);
  Eigen::Vector2d tau;
  const Eigen::Vector4d x0 = nmpc::PaperLoopOptions().x0;
  const nmpc::StepSummary s = c.Step(x0, preview, &tau);
  ASSERT_EQ(s.status, nmpc::Status::kConverged) << s.message;
  // Roll the plan out with the nominal model: every predicted state within the bound.
  nmpc::AutoDiffDynamics<nmpc::TwoLinkArm> dyn(nominal, nmpc::Discretization{});
  Eigen::Vector4d x = x0, next;
  for (int j = 0; j < 10; ++j) {
    const Eigen::Vector2d u = c.plan().segment<2>(2 * j);
    ASSERT_TRUE(dyn.Discrete(x, u, &next));
    EXPECT_LE(std::abs(next[2] + next[3]), 0.5 + 1e-6) << "stage " << j + 1;
    x = next;
  }
  EXPECT_THROW(c.AddStageConstraint<1>([](const auto*, const auto*, auto* g) { g[0] = 0.0 * g[0]; },
                                       Eigen::Matrix<double, 1, 1>(1.0),
                                       Eigen::Matrix<double, 1, 1>(0.0)),
               std::invalid_argument);
}

}  // namespace
