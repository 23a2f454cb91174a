#include <iostream>

#include "nmpc/sim/scenario_file.h"

int main() {
  const nmpc::ArmScenario s = nmpc::ParseArmScenario("duration: 2\nplant_substeps: 20\n", "inline");
  std::cout << "consumer_scenario: " << s.loop.steps << " steps, " << s.loop.plant_substeps
            << " plant substeps\n";
  return s.loop.steps == 200 && s.loop.plant_substeps == 20 ? 0 : 1;
}
