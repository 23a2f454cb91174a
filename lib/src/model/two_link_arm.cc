#include "nmpc/model/two_link_arm.h"

#include <stdexcept>

#include "common/check.h"

namespace nmpc {

TwoLinkArmParameters TwoLinkArmParameters::Scaled(double delta) const {
  if (!std::isfinite(delta) || 1.0 + delta <= 0.0) {
    throw std::invalid_argument(internal::Describe("mismatch delta", delta) +
                                " must be finite and > -1");
  }
  const double s = 1.0 + delta;
  TwoLinkArmParameters p = *this;
  for (double* v : {&p.m1, &p.m2, &p.l1, &p.l2, &p.lc1, &p.lc2, &p.I1, &p.I2,
                    &p.b1, &p.b2}) {
    *v *= s;
  }
  return p;
}

bool TwoLinkArmParameters::IsValid(std::string* why) const {
  using internal::CheckNonNegative;
  using internal::CheckPositive;
  return CheckPositive("m1", m1, why) && CheckPositive("m2", m2, why) &&
         CheckPositive("l1", l1, why) && CheckPositive("l2", l2, why) &&
         CheckPositive("lc1", lc1, why) && CheckPositive("lc2", lc2, why) &&
         CheckPositive("I1", I1, why) && CheckPositive("I2", I2, why) &&
         CheckNonNegative("b1", b1, why) && CheckNonNegative("b2", b2, why) &&
         internal::CheckFinite("g", g, why);
}

TwoLinkArm::TwoLinkArm(const TwoLinkArmParameters& p) : p_(p) {
  std::string why;
  if (!p_.IsValid(&why)) {
    throw std::invalid_argument("TwoLinkArmParameters: " + why);
  }
}

}  // namespace nmpc
