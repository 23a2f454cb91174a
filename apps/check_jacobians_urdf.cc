// nmpc_check_jacobians --urdf FILE --tip LINK: the model checks of a URDF
// chain, one instantiation per joint count (its own translation unit, so
// that the Jets of up to 7 joints compile beside the rest).
#include <stdexcept>
#include <utility>

#include "common/model_checks.h"
#include "nmpc/urdf/urdf_chain.h"

namespace nmpc::apps {
namespace {

template <int N>
void AddChain(const SerialChainDescription& d, std::vector<Check>* checks) {
  const SerialChain<N> chain(d);
  SampleBox box = DefaultBox(N);
  for (int i = 0; i < N; ++i) {
    if (std::isfinite(chain.lower()(i)) && std::isfinite(chain.upper()(i))) {
      box.lower(i) = chain.lower()(i);
      box.upper(i) = chain.upper()(i);
    }
    if (std::isfinite(chain.velocity_limit()(i))) box.rate(i) = chain.velocity_limit()(i);
    if (std::isfinite(chain.effort_limit()(i))) box.torque(i) = chain.effort_limit()(i);
  }
  const std::size_t first = checks->size();
  AddModelChecks("urdf", chain, checks, box);
  // A URDF has no rotor inertia: a light wrist link (0.54 kg on the Panda) at
  // its torque limit accelerates at 1e4 rad/s^2, where a 1e-6 step's rounding
  // (eps |f| / h) reaches 1e-5. A step of 1e-3 with one Richardson
  // extrapolation is the best of 3e-3, 1e-3 and 1e-4 on the Panda
  // (tests/urdf/urdf_chain_test.cc, PandaFiniteDifferenceStepSweep).
  for (std::size_t i = first; i < checks->size(); ++i) {
    (*checks)[i].fd_step = 1e-3;
    (*checks)[i].extrapolate = true;
  }
}

template <int... N>
void Dispatch(int n, const std::string& file, const SerialChainDescription& d,
              std::vector<Check>* checks, std::integer_sequence<int, N...>) {
  const bool found = ((n == N + 1 ? (AddChain<N + 1>(d, checks), true) : false) || ...);
  if (!found) {
    throw std::runtime_error(file + ": the chain has " + std::to_string(n) +
                             " moving joints; nmpc_check_jacobians takes 1 to " +
                             std::to_string(kMaxUrdfJoints));
  }
}

}  // namespace

void AddUrdfChecks(const std::string& file, const std::string& base, const std::string& tip,
                   std::vector<Check>* checks) {
  UrdfChainOptions options;
  options.base = base;
  options.tip = tip;
  const UrdfChain chain = ReadUrdfChain(file, options);
  Dispatch(static_cast<int>(chain.description.joints.size()), file, chain.description, checks,
           std::make_integer_sequence<int, kMaxUrdfJoints>());
}

}  // namespace nmpc::apps
