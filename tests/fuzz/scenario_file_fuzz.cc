// Fuzz target: the scenario-file parser (nmpc/sim/scenario_file.h, YAML
// through yaml-cpp). Any input must parse or throw ScenarioError; what it
// accepts must be a scenario every controller accepts.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "nmpc/sim/scenario_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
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
