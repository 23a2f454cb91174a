#include "nmpc/ipopt/ipopt_nmpc.h"

#include "common/check.h"

namespace nmpc {

bool IpoptNmpcOptions::IsValid(int joints, std::string* why) const {
  if (horizon < 1) {
    return internal::Fail(why, "horizon = " + std::to_string(horizon) + " must be >= 1");
  }
  if (torque_limit.size() != 0) {
    if (torque_limit.size() != joints) {
      return internal::Fail(why, "torque_limit has " + std::to_string(torque_limit.size()) +
                                     " entries, expected 0 or " + std::to_string(joints));
    }
    for (int i = 0; i < torque_limit.size(); ++i) {
      const std::string name = "torque_limit(" + std::to_string(i) + ")";
      if (!(torque_limit[i] > 0.0)) {  // +inf allowed: no limit on that joint
        return internal::Fail(why, internal::Describe(name.c_str(), torque_limit[i]) +
                                       " must be > 0");
      }
    }
  }
  return discretization.IsValid(why) && weights.IsValid(joints, why) && ipopt.IsValid(why);
}

}  // namespace nmpc
