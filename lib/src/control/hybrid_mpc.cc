#include "nmpc/control/hybrid_mpc.h"

#include "common/check.h"

namespace nmpc {

bool HybridMpcOptions::IsValid(int joints, std::string* why) const {
  if (horizon < 1) {
    return internal::Fail(why, "horizon = " + std::to_string(horizon) + " must be >= 1");
  }
  return IsValidTorqueLimit(torque_limit, joints, why) && discretization.IsValid(why) &&
         weights.IsValid(joints, why);
}

}  // namespace nmpc
