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
#include <type_traits>
#include <vector>

#include "nmpc/control/controller.h"
#include "nmpc/control/gauss_newton_nmpc.h"
#include "nmpc/control/hybrid_mpc.h"
#include "nmpc/control/ocp_nmpc.h"
#include "nmpc/control/pd_id.h"
#include "nmpc/model/two_link_arm.h"
#include "nmpc/sim/closed_loop.h"
#include "nmpc/sim/gp_training.h"
#include "nmpc/sim/reference.h"

namespace nmpc {

SinusoidReference<TwoLinkArm> PaperReference();
ClosedLoopOptions<TwoLinkArm> PaperLoopOptions();

// The torque-limited scenario: the paper scenario with |tau1| <= 25 N m and
// |tau2| <= 7 N m, applied by the plant (saturation) and known to the
// controllers.
Eigen::Vector2d TorqueLimits();
// "paper" or "torque_limited"; throws std::invalid_argument otherwise.
ClosedLoopOptions<TwoLinkArm> ScenarioLoopOptions(const std::string& scenario);
// The controllers' torque limits of a scenario: empty for "paper".
Eigen::VectorXd ScenarioTorqueLimit(const std::string& scenario);

// "pd_id", "mpc", "nmpc", "gp_id", "gp_mpc", "gp_nmpc" (the paper's six),
// then "gp_id_sparse", "gp_mpc_sparse", "gp_nmpc_sparse", then the
// real-time iterations "nmpc_rti", "gp_nmpc_rti".
const std::vector<std::string>& ArmControllerNames();
// True for names that need GP models.
bool NeedsGps(const std::string& name);
bool IsSparse(const std::string& name);

// The options of the controller families: pd_id (and gp_id), mpc (gp_mpc),
// nmpc (gp_nmpc, the *_rti variants with real_time_iteration set). Defaults:
// the paper's tuning, no torque limits.
struct ArmControllerOptions {
  PdIdOptions pd_id;
  HybridMpcOptions mpc;
  GaussNewtonNmpcOptions nmpc;

  // The same limits in each family (empty: none).
  void SetTorqueLimit(const Eigen::VectorXd& limit);
};

// The controller `name` with the given options for any manipulator's
// nominal model (the two-link arm's: MakeArmController below); the gp_*
// names take their GPs from `gps`, one per joint. Throws
// std::invalid_argument as MakeArmController does.
template <class Model>
std::unique_ptr<Controller<Model>> MakePaperController(const std::string& name,
                                                       const Model& nominal,
                                                       const ArmGpModels* gps,
                                                       const ArmControllerOptions& options);

// The controller `name` with the given options for the nominal model.
std::unique_ptr<Controller<TwoLinkArm>> MakeArmController(const std::string& name,
                                                          const TwoLinkArm& nominal,
                                                          const ArmGpModels* gps,
                                                          const ArmControllerOptions& options);

// A controller with the paper's tuning for the given nominal model. The gp_*
// controllers use `gps` (pass the sparse models for *_sparse names). Throws
// std::invalid_argument naming the controller when the name is unknown or
// its GPs are missing.
// `torque_limit` (empty: none) goes to the controller's options.
std::unique_ptr<Controller<TwoLinkArm>> MakeArmController(
    const std::string& name, const TwoLinkArm& nominal, const ArmGpModels* gps = nullptr,
    const Eigen::VectorXd& torque_limit = Eigen::VectorXd());

namespace internal {
// The family of a controller name ("pd_id", "mpc", "nmpc", "gp_id",
// "gp_mpc", "gp_nmpc") with *rti set for the *_rti names; throws
// std::invalid_argument for an unknown name or a gp_* one without GPs.
std::string ControllerFamily(const std::string& name, bool have_gps, bool* rti);
}  // namespace internal

template <class Model>
std::unique_ptr<Controller<Model>> MakePaperController(const std::string& name,
                                                       const Model& nominal,
                                                       const ArmGpModels* gps,
                                                       const ArmControllerOptions& options) {
  bool rti = false;
  const std::string base = internal::ControllerFamily(name, gps != nullptr, &rti);
  GaussNewtonNmpcOptions gn = options.nmpc;
  gn.real_time_iteration = rti;  // the name says which
  std::unique_ptr<Controller<Model>> c;
  if (base == "pd_id") c = std::make_unique<PdId<Model>>(nominal, options.pd_id);
  if (base == "mpc") c = std::make_unique<HybridMpc<Model>>(nominal, options.mpc);
  if (base == "gp_id") {
    c = std::make_unique<PdId<Model>>(nominal, options.pd_id,
                                      gps->template InverseCorrection<Model>());
  }
  if (base == "gp_mpc") {
    c = std::make_unique<HybridMpc<Model>>(nominal, options.mpc,
                                           gps->template ForwardCorrection<Model>(),
                                           gps->template InverseCorrection<Model>());
  }
  if (base == "nmpc" || base == "gp_nmpc") {
    std::shared_ptr<const VelocityCorrection<Model>> forward;
    if (base == "gp_nmpc") forward = gps->template ForwardCorrection<Model>();
    if (gn.UsesMultipleShooting(std::is_same_v<Model, TwoLinkArm>)) {
      c = std::make_unique<OcpNmpc<Model>>(nominal, gn, forward);
    } else {
      c = std::make_unique<GaussNewtonNmpc<Model>>(nominal, gn, forward);
    }
  }
  c->set_name(name);
  return c;
}

}  // namespace nmpc

#endif  // NMPC_SIM_PAPER_SCENARIO_H_
