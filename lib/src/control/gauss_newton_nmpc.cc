#include "nmpc/control/gauss_newton_nmpc.h"

#include "common/check.h"

namespace nmpc {

bool GaussNewtonNmpcOptions::IsValid(int joints, std::string* why) const {
  using internal::Fail;
  if (!PredictionOptions::IsValid(joints, why)) return false;
  if (max_iterations < 1) {
    return Fail(why, "max_iterations = " + std::to_string(max_iterations) + " must be >= 1");
  }
  if (max_line_search_steps < 0) {
    return Fail(why, "max_line_search_steps = " + std::to_string(max_line_search_steps) +
                         " must be >= 0");
  }
  if (!internal::CheckPositive("step_tolerance", step_tolerance, why)) return false;
  if (!(cost_resolution >= 0.0 && cost_resolution < 1e-3)) {
    return Fail(why, internal::Describe("cost_resolution", cost_resolution) +
                         " must be in [0, 1e-3)");
  }
  if (!(armijo > 0.0 && armijo < 0.5)) {
    return Fail(why, internal::Describe("armijo", armijo) + " must be in (0, 0.5)");
  }
  return true;
}

}  // namespace nmpc
