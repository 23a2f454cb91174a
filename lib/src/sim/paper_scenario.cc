#include "nmpc/sim/paper_scenario.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>


namespace nmpc {

SinusoidReference<TwoLinkArm> PaperReference() {
  SinusoidReference<TwoLinkArm> r;
  r.amplitude << M_PI / 3, M_PI / 6;
  r.frequency << 1.0, 1.0;
  r.phase << 0.0, 0.0;
  return r;
}

ClosedLoopOptions<TwoLinkArm> PaperLoopOptions() {
  ClosedLoopOptions<TwoLinkArm> o;
  o.dt = 0.01;
  o.steps = 1000;
  o.plant_substeps = 10;
  o.x0 << M_PI / 4, 0.0, 0.0, 0.0;
  return o;
}

Eigen::Vector2d TorqueLimits() { return Eigen::Vector2d(25.0, 7.0); }

ClosedLoopOptions<TwoLinkArm> ScenarioLoopOptions(const std::string& scenario) {
  ClosedLoopOptions<TwoLinkArm> o = PaperLoopOptions();
  if (scenario == "torque_limited") {
    o.torque_limit = TorqueLimits();
  } else if (scenario != "paper") {
    throw std::invalid_argument("unknown scenario '" + scenario +
                                "' (known: paper, torque_limited)");
  }
  return o;
}

Eigen::VectorXd ScenarioTorqueLimit(const std::string& scenario) {
  ScenarioLoopOptions(scenario);  // validates the name
  return scenario == "torque_limited" ? Eigen::VectorXd(TorqueLimits()) : Eigen::VectorXd();
}

const std::vector<std::string>& ArmControllerNames() {
  static const std::vector<std::string> names = {
      "pd_id",        "mpc",           "nmpc",           "gp_id",
      "gp_mpc",       "gp_nmpc",       "gp_id_sparse",   "gp_mpc_sparse",
      "gp_nmpc_sparse", "nmpc_rti",    "gp_nmpc_rti"};
  return names;
}

bool NeedsGps(const std::string& name) { return name.rfind("gp_", 0) == 0; }
namespace {

bool EndsWith(const std::string& name, const std::string& suffix) {
  return name.size() > suffix.size() &&
         name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Removes `suffix` from the end of *name if it is there.
bool StripSuffix(std::string* name, const std::string& suffix) {
  if (!EndsWith(*name, suffix)) return false;
  name->resize(name->size() - suffix.size());
  return true;
}

}  // namespace

bool IsSparse(const std::string& name) { return EndsWith(name, "_sparse"); }

void ArmControllerOptions::SetTorqueLimit(const Eigen::VectorXd& limit) {
  pd_id.torque_limit = limit;
  mpc.torque_limit = limit;
  nmpc.torque_limit = limit;
}

std::unique_ptr<Controller<TwoLinkArm>> MakeArmController(const std::string& name,
                                                          const TwoLinkArm& nominal,
                                                          const ArmGpModels* gps,
                                                          const Eigen::VectorXd& torque_limit) {
  ArmControllerOptions options;
  options.SetTorqueLimit(torque_limit);
  return MakeArmController(name, nominal, gps, options);
}

std::unique_ptr<Controller<TwoLinkArm>> MakeArmController(const std::string& name,
                                                          const TwoLinkArm& nominal,
                                                          const ArmGpModels* gps,
                                                          const ArmControllerOptions& options) {
  return MakePaperController(name, nominal, gps, options);
}

namespace internal {

std::string ControllerFamily(const std::string& name, bool have_gps, bool* rti) {
  const std::vector<std::string>& names = ArmControllerNames();
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    std::string known;
    for (const std::string& n : names) known += (known.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown controller '" + name + "' (known: " + known + ")");
  }
  std::string base = name;
  StripSuffix(&base, "_sparse");
  *rti = StripSuffix(&base, "_rti");
  if (NeedsGps(base) && !have_gps) {
    throw std::invalid_argument("controller '" + name + "' needs GP models");
  }
  return base;
}

}  // namespace internal

}  // namespace nmpc
