#include "nmpc/model/pendulum.h"

#include <stdexcept>

#include "common/check.h"

namespace nmpc {

bool PendulumParameters::IsValid(std::string* why) const {
  using internal::CheckPositive;
  return CheckPositive("mass", mass, why) &&
         CheckPositive("length", length, why) &&
         internal::CheckNonNegative("inertia", inertia, why) &&
         internal::CheckNonNegative("damping", damping, why) &&
         internal::CheckFinite("g", g, why);
}

Pendulum::Pendulum(const PendulumParameters& p) : p_(p) {
  std::string why;
  if (!p_.IsValid(&why)) throw std::invalid_argument("PendulumParameters: " + why);
}

}  // namespace nmpc
