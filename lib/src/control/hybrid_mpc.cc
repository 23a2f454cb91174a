#include "nmpc/control/hybrid_mpc.h"

#include "common/check.h"

namespace nmpc {

bool HybridMpcOptions::IsValid(int joints, std::string* why) const {
  if (!PredictionOptions::IsValid(joints, why)) return false;
  if (max_qp_iterations < 1) {
    return internal::Fail(why, "max_qp_iterations = " + std::to_string(max_qp_iterations) +
                                   " must be >= 1");
  }
  return true;
}

}  // namespace nmpc
