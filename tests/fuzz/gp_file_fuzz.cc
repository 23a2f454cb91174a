// Fuzz target: the GP model file parser (docs/gp_file_format.md). Any input
// must either load or be rejected with std::runtime_error; a GP that loads
// must predict finite means and variances.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>

#include "nmpc/gp/gaussian_process.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const nmpc::GaussianProcess gp = nmpc::GaussianProcess::Parse(in, "fuzz.gp");
    const Eigen::VectorXd x = gp.input_mean();
    const double m = gp.Mean(x), v = gp.Variance(x);
    if (!std::isfinite(m) || !std::isfinite(v) || v < 0.0) std::abort();
  } catch (const std::runtime_error&) {
    // rejected with a message: what a bad file must give
  }
  return 0;
}
