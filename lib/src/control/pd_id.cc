#include "nmpc/control/pd_id.h"

#include "common/check.h"

namespace nmpc {

bool PdIdOptions::IsValid(std::string* why) const {
  return internal::CheckPositive("natural_frequency", natural_frequency, why) &&
         internal::CheckPositive("damping_ratio", damping_ratio, why) &&
         IsValidTorqueLimit(torque_limit, static_cast<int>(torque_limit.size()), why);
}

}  // namespace nmpc
