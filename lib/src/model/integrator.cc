#include "nmpc/model/integrator.h"

#include "common/check.h"

namespace nmpc {

bool Discretization::IsValid(std::string* why) const {
  if (!internal::CheckPositive("Discretization::dt", dt, why)) return false;
  if (substeps < 1) {
    return internal::Fail(why, "Discretization::substeps = " +
                                   std::to_string(substeps) + " must be >= 1");
  }
  return true;
}

}  // namespace nmpc
