#include "nmpc/sim/paper_scenario.h"

#include <stdexcept>

#include <gtest/gtest.h>

namespace nmpc {
namespace {

double MeanRmse(const std::string& controller, double delta) {
  auto c = MakeArmController(controller, TwoLinkArm(TwoLinkArmParameters().Scaled(delta)));
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), PaperLoopOptions());
  const auto& run = loop.Run(c.get());
  EXPECT_EQ(run.failures, 0) << controller;
  EXPECT_FALSE(run.plant_diverged) << controller;
  return run.rmse.mean();
}

class PaperMismatch : public ::testing::TestWithParam<double> {};

TEST_P(PaperMismatch, PredictiveControllersTrackBetterThanPdId) {
  const double pd = MeanRmse("pd_id", GetParam());
  EXPECT_LT(MeanRmse("mpc", GetParam()), pd);
  EXPECT_LT(MeanRmse("nmpc", GetParam()), pd);
}

INSTANTIATE_TEST_SUITE_P(Deltas, PaperMismatch, ::testing::Values(0.1, 0.2, 0.3));

TEST(TorqueLimitedScenario, NoControllerCommandsBeyondTheLimits) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.3));
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(),
                              ScenarioLoopOptions("torque_limited"));
  for (const char* name : {"pd_id", "mpc", "nmpc"}) {
    auto c = MakeArmController(name, nominal, nullptr, ScenarioTorqueLimit("torque_limited"));
    const auto& run = loop.Run(c.get());
    EXPECT_LE(run.max_abs_tau[0], 25.0) << name;
    EXPECT_LE(run.max_abs_tau[1], 7.0) << name;
    for (const auto& s : run.steps) ASSERT_TRUE(s.tau.allFinite()) << name;
  }
  // The constrained NMPC keeps tracking; its limits bind in the transient.
  auto c = MakeArmController("nmpc", nominal, nullptr, ScenarioTorqueLimit("torque_limited"));
  const auto& run = loop.Run(c.get());
  EXPECT_EQ(run.failures, 0);
  EXPECT_LT(run.rmse.mean(), 0.3);
  EXPECT_DOUBLE_EQ(run.max_abs_tau[1], 7.0);
  EXPECT_THROW(ScenarioLoopOptions("moon"), std::invalid_argument);
}

TEST(PaperScenario, MatchesScenarioMd) {
  const ClosedLoopOptions<TwoLinkArm> o = PaperLoopOptions();
  EXPECT_EQ(o.steps, 1000);
  EXPECT_EQ(o.plant_substeps, 10);
  EXPECT_DOUBLE_EQ(o.dt, 0.01);
  EXPECT_DOUBLE_EQ(o.x0[0], M_PI / 4);
  const auto r = PaperReference().Sample(0.5);
  EXPECT_DOUBLE_EQ(r.q[0], M_PI / 3 * std::sin(0.5));
  EXPECT_DOUBLE_EQ(r.dq[1], M_PI / 6 * std::cos(0.5));
}

TEST(PaperScenario, UnknownControllerIsNamed) {
  try {
    MakeArmController("lqr", TwoLinkArm());
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'lqr'"), std::string::npos);
  }
}

}  // namespace
}  // namespace nmpc
