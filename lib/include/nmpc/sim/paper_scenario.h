// The paper scenario of SCENARIO.md, ready to run: the two-link arm plant
// (Table I), the reference q_ref = (pi/3 sin t, pi/6 sin t), the start
// q = (pi/4, 0), dq = 0, dt = 0.01 s, 1000 steps, plant RK4 with 10 substeps,
// and the paper's controllers by name with their default (paper) tuning.
//
//   auto c = nmpc::MakeArmController("nmpc", nmpc::TwoLinkArm(
//                nmpc::TwoLinkArmParameters().Scaled(0.2)));
//   nmpc::ClosedLoop<nmpc::TwoLinkArm> loop(nmpc::TwoLinkArm(),
//       nmpc::PaperReference(), nmpc::PaperLoopOptions());
//   const auto& run = loop.Run(c.get());
#ifndef NMPC_SIM_PAPER_SCENARIO_H_
#define NMPC_SIM_PAPER_SCENARIO_H_

#include <memory>
#include <string>
#include <vector>

#include "nmpc/control/controller.h"
#include "nmpc/model/two_link_arm.h"
#include "nmpc/sim/closed_loop.h"
#include "nmpc/sim/reference.h"

namespace nmpc {

SinusoidReference<TwoLinkArm> PaperReference();
ClosedLoopOptions<TwoLinkArm> PaperLoopOptions();

// "pd_id", "mpc", "nmpc", in the paper's order.
const std::vector<std::string>& ArmControllerNames();

// A controller with the paper's tuning for the given nominal model. Throws
// std::invalid_argument naming the controller when the name is unknown.
std::unique_ptr<Controller<TwoLinkArm>> MakeArmController(const std::string& name,
                                                          const TwoLinkArm& nominal);

}  // namespace nmpc

#endif  // NMPC_SIM_PAPER_SCENARIO_H_
