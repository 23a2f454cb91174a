#include "nmpc/control/error_state.h"

#include "common/check.h"

namespace nmpc {

bool StageWeights::IsValid(int joints, std::string* why) const {
  if (state.size() != 3 * joints) {
    return internal::Fail(why, "state weights (Q diagonal) have " +
                                   std::to_string(state.size()) + " entries, expected " +
                                   std::to_string(3 * joints) + " (e, de, zeta per joint)");
  }
  if (input.size() != joints) {
    return internal::Fail(why, "input weights (R diagonal) have " +
                                   std::to_string(input.size()) + " entries, expected " +
                                   std::to_string(joints));
  }
  for (int i = 0; i < state.size(); ++i) {
    const std::string name = "Q(" + std::to_string(i) + ")";
    if (!internal::CheckNonNegative(name.c_str(), state[i], why)) return false;
  }
  for (int i = 0; i < input.size(); ++i) {
    const std::string name = "R(" + std::to_string(i) + ")";
    if (!internal::CheckPositive(name.c_str(), input[i], why)) return false;
  }
  return true;
}

bool PredictionOptions::IsValid(int joints, std::string* why) const {
  if (horizon < 1) {
    return internal::Fail(why, "horizon = " + std::to_string(horizon) + " must be >= 1");
  }
  return IsValidTorqueLimit(torque_limit, joints, why) && discretization.IsValid(why) &&
         weights.IsValid(joints, why);
}

bool IsValidTorqueLimit(const Eigen::VectorXd& limit, int joints, std::string* why) {
  if (limit.size() == 0) return true;
  if (limit.size() != joints) {
    return internal::Fail(why, "torque_limit has " + std::to_string(limit.size()) +
                                   " entries, expected 0 or " + std::to_string(joints));
  }
  for (int i = 0; i < limit.size(); ++i) {
    if (!(limit[i] > 0.0)) {
      const std::string name = "torque_limit(" + std::to_string(i) + ")";
      return internal::Fail(why, internal::Describe(name.c_str(), limit[i]) + " must be > 0");
    }
  }
  return true;
}

}  // namespace nmpc
