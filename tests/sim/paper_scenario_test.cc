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
