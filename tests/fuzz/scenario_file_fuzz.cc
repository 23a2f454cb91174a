// Fuzz target: the scenario-file parsers (nmpc/sim/scenario_file.h, YAML
// through yaml-cpp), the two-link arm's and a URDF robot's. Any input must
// parse or throw ScenarioError; what they accept must be a scenario every
// controller accepts, with every per-joint value sized for the robot's joints.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "nmpc/sim/scenario_file.h"

namespace {

void CheckChainScenario(const std::string& text) {
  nmpc::ChainScenario s;
  try {
    s = nmpc::ParseChainScenario(text, "fuzz.yaml");
  } catch (const nmpc::ScenarioError&) {
    return;
  }
  const int n = s.joints;
  std::string why;
  if (n < 1 || s.urdf.empty() || s.tip.empty() || s.trials.empty() || s.steps < 1 ||
      s.offset.size() != n || s.start_q.size() != n || s.start_dq.size() != n ||
      !s.start_q.allFinite() || (s.armature.size() != 0 && s.armature.size() != n) ||
      (!s.torque_limit_from_urdf && s.torque_limit.size() != 0 && s.torque_limit.size() != n) ||
      s.excitation_centre.size() != n || s.excitation_scale.size() != n ||
      !s.excitation_scale.allFinite() || !s.armature.allFinite() ||
      !s.controllers.pd_id.IsValid(&why) || !s.controllers.mpc.IsValid(n, &why) ||
      !s.controllers.nmpc.IsValid(n, &why) || !s.ipopt_nmpc.weights.IsValid(n, &why) ||
      !s.excitation.IsValid(&why)) {
    std::abort();
  }
  for (const auto& term : s.sines) {
    if (term.amplitude.size() != n || term.frequency.size() != n || term.phase.size() != n) {
      std::abort();
    }
  }
  for (const auto& t : s.trials) {
    if (t.label.empty() || !(t.delta > -1.0)) std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  CheckChainScenario(text);
  nmpc::ArmScenario s;
  try {
    s = nmpc::ParseArmScenario(text, "fuzz.yaml");
  } catch (const nmpc::ScenarioError&) {
    return 0;  // rejected with a message: exit status 2 in nmpc_compare
  }
  std::string why;
  if (!s.loop.IsValid(&why) || !s.controllers.pd_id.IsValid(&why) ||
      !s.controllers.mpc.IsValid(2, &why) || !s.controllers.nmpc.IsValid(2, &why) ||
      !s.ipopt_nmpc.weights.IsValid(2, &why) || s.trials.empty()) {
    std::abort();
  }
  for (const nmpc::MismatchTrial& t : s.trials) {
    if (t.label.empty() || !t.nominal.IsValid(&why)) std::abort();
  }
  if (!(s.sweep.low > -1.0) || !(s.sweep.high >= s.sweep.low)) std::abort();
  if (s.sparse_points < 3 || s.sparse_points > s.excitation.steps) std::abort();
  return 0;
}
