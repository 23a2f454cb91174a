#include "nmpc/sim/paper_scenario.h"

#include <cmath>
#include <stdexcept>

#include "nmpc/control/gauss_newton_nmpc.h"
#include "nmpc/control/hybrid_mpc.h"
#include "nmpc/control/pd_id.h"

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

const std::vector<std::string>& ArmControllerNames() {
  static const std::vector<std::string> names = {"pd_id", "mpc", "nmpc"};
  return names;
}

std::unique_ptr<Controller<TwoLinkArm>> MakeArmController(const std::string& name,
                                                          const TwoLinkArm& nominal) {
  if (name == "pd_id") return std::make_unique<PdId<TwoLinkArm>>(nominal, PdIdOptions{});
  if (name == "mpc") {
    return std::make_unique<HybridMpc<TwoLinkArm>>(nominal, HybridMpcOptions{});
  }
  if (name == "nmpc") {
    return std::make_unique<GaussNewtonNmpc<TwoLinkArm>>(nominal, GaussNewtonNmpcOptions{});
  }
  std::string known;
  for (const std::string& n : ArmControllerNames()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown controller '" + name + "' (known: " + known + ")");
}

}  // namespace nmpc
