#include "nmpc/ipopt/ipopt_nmpc.h"

#include "common/check.h"

namespace nmpc {

bool IpoptNmpcOptions::IsValid(int joints, std::string* why) const {
  return PredictionOptions::IsValid(joints, why) && ipopt.IsValid(why);
}

}  // namespace nmpc
