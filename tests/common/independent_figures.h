// The closed-loop figures that two solvers outside this code give for the
// paper's converged NMPC (CasADi + Ipopt and acados v0.5.5, horizon 10, one
// RK4 step per interval; 6 digits as issues 13 and 14 quote them), and the
// check every transcription of that problem must pass against them.
#ifndef NMPC_TESTS_COMMON_INDEPENDENT_FIGURES_H_
#define NMPC_TESTS_COMMON_INDEPENDENT_FIGURES_H_

#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace testing {

struct IndependentFigure {
  const char* scenario;
  double delta, rmse_q1, rmse_q2;
};
inline constexpr IndependentFigure kIndependentFigures[] = {
    {"paper", 0.1, 0.111353, 0.033535},
    {"paper", 0.0, 0.098763, 0.025002},
    {"torque_limited", 0.1, 0.327344, 0.105896}};

// The paper scenario's closed loop (scenario "paper" or "torque_limited") of
// controller c on the true arm, for `steps` steps.
inline ClosedLoopResult<TwoLinkArm> RunScenarioLoop(Controller<TwoLinkArm>* c,
                                                    const char* scenario, int steps = 1000) {
  ClosedLoopOptions<TwoLinkArm> o = ScenarioLoopOptions(scenario);
  o.steps = steps;
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), o);
  return loop.Run(c);
}

// For each figure: the 1000-step closed loop of the controller that
// make(nominal, torque_limit) builds (the nominal arm scaled by 1 + delta),
// its RMSE within 6e-7 rad of the figure, no failed step; with limits, no
// torque beyond them and the first one reached.
template <class Make>
void ExpectIndependentFigures(Make&& make, const std::string& label) {
  for (const IndependentFigure& f : kIndependentFigures) {
    const Eigen::VectorXd limit = ScenarioTorqueLimit(f.scenario);
    std::unique_ptr<Controller<TwoLinkArm>> c =
        make(TwoLinkArm(TwoLinkArmParameters().Scaled(f.delta)), limit);
    const ClosedLoopResult<TwoLinkArm> run = RunScenarioLoop(c.get(), f.scenario);
    const std::string where = label + " " + f.scenario + " delta " + std::to_string(f.delta);
    EXPECT_EQ(run.failures, 0) << where;
    EXPECT_NEAR(run.rmse[0], f.rmse_q1, 6e-7) << where;
    EXPECT_NEAR(run.rmse[1], f.rmse_q2, 6e-7) << where;
    if (limit.size() > 0) {
      for (int i = 0; i < 2; ++i) EXPECT_LE(run.max_abs_tau[i], limit[i] + 1e-9) << where;
      EXPECT_GE(run.max_abs_tau[0], limit[0] - 1e-6) << where << ": the limit binds";
    }
  }
}

}  // namespace testing
}  // namespace nmpc

#endif  // NMPC_TESTS_COMMON_INDEPENDENT_FIGURES_H_
