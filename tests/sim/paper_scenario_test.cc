#include "nmpc/sim/paper_scenario.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "common/independent_figures.h"
#include "nmpc/sim/gp_training.h"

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

// The converged condensed NMPC (nmpc) against the closed-loop RMSE that two
// other solvers give on the same problem (CasADi + Ipopt and acados v0.5.5,
// horizon 10, one RK4 step per interval; figures as issues 13 and 14 quote
// them, 6 digits): a 2x regression, or any change of the optimum, fails.
TEST(PaperScenario, ConvergedNmpcMatchesTwoIndependentSolvers) {
  testing::ExpectIndependentFigures(
      [](const TwoLinkArm& nominal, const Eigen::VectorXd& limit) {
        return MakeArmController("nmpc", nominal, nullptr, limit);
      },
      "nmpc");
}

// Every controller of the comparison, the GP ones included (small GPs:
// the same code at any size), with the scenario's limits: no command beyond
// them on any step, and no failure.
TEST(TorqueLimitedScenario, EveryControllerKeepsItsCommandsWithinTheLimits) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.3));
  ExcitationOptions e;
  e.steps = 300;
  const ArmGpModels gps = TrainArmGps(CollectArmTrainingData(TwoLinkArm(), nominal, e),
                                      PaperGpOptions());
  const ArmGpModels sparse = gps.Sparse(100);
  ClosedLoopOptions<TwoLinkArm> o = ScenarioLoopOptions("torque_limited");
  o.steps = 300;  // the transient, where the limits bind
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), o);
  const Eigen::VectorXd limit = ScenarioTorqueLimit("torque_limited");
  for (const std::string& name : ArmControllerNames()) {
    auto c = MakeArmController(name, nominal, IsSparse(name) ? &sparse : &gps, limit);
    const auto& run = loop.Run(c.get());
    EXPECT_EQ(run.failures, 0) << name;
    EXPECT_FALSE(run.plant_diverged) << name;
    for (const auto& s : run.steps) {
      ASSERT_TRUE(s.tau.allFinite()) << name << " at t = " << s.t;
      ASSERT_LE(std::abs(s.tau[0]), limit[0]) << name << " at t = " << s.t;
      ASSERT_LE(std::abs(s.tau[1]), limit[1]) << name << " at t = " << s.t;
    }
    // The limits bind in this transient for all but the GP-corrected
    // inverse dynamics (gp_id peaks at 78 % of a limit here): the test
    // exercises every constrained path.
    const double peak = std::max(run.max_abs_tau[0] / limit[0], run.max_abs_tau[1] / limit[1]);
    if (name.rfind("gp_id", 0) != 0) EXPECT_GT(peak, 0.99) << name << ": the limits never bound";
  }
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
