// Fuzz target: the URDF chain reader (nmpc/urdf/urdf_chain.h, urdfdom
// underneath). Any input must either load or be rejected with
// std::runtime_error (tried with three bases and two tips); a two- or
// seven-joint chain that loads must build a
// model (or be refused with std::invalid_argument) whose xdot at rest is
// finite or reported as a failure.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "nmpc/urdf/urdf_chain.h"

namespace {

template <int N>
void Evaluate(const nmpc::SerialChainDescription& d) {
  try {
    const nmpc::SerialChain<N> chain(d);
    double x[2 * N] = {}, u[N] = {}, xdot[2 * N];
    if (chain(x, u, xdot)) {
      for (double v : xdot) {
        if (!std::isfinite(v)) std::abort();
      }
    }
  } catch (const std::invalid_argument&) {
    // a chain that moves no mass at q = 0: refused with a message
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string xml(reinterpret_cast<const char*>(data), size);
  for (const char* base : {"", "link1", "panda_link2"}) {
    for (const char* tip : {"tip", "panda_link8"}) {
      nmpc::UrdfChainOptions options;
      options.base = base;
      options.tip = tip;
      try {
        const nmpc::UrdfChain chain = nmpc::ParseUrdfChain(xml, "fuzz.urdf", options);
        std::string why;
        if (!chain.description.IsValid(&why)) std::abort();  // the reader returns valid ones only
        if (chain.description.joints.size() == 2) Evaluate<2>(chain.description);
        if (chain.description.joints.size() == 7) Evaluate<7>(chain.description);
      } catch (const std::runtime_error&) {
        // rejected with a message: what a bad file must give
      }
    }
  }
  return 0;
}
