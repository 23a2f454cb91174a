#include "nmpc/ipopt/ipopt_nmpc.h"

#include "common/check.h"

namespace nmpc {

bool IpoptNmpcOptions::IsValid(int joints, std::string* why) const {
  if (!PredictionOptions::IsValid(joints, why) || !ipopt.IsValid(why)) return false;
  if (transcription != Transcription::kAuto && transcription != Transcription::kCondensed &&
      transcription != Transcription::kMultipleShooting &&
      transcription != Transcription::kOcpCondensed) {
    if (why) {
      *why = "transcription must be kAuto, kCondensed, kMultipleShooting or kOcpCondensed";
    }
    return false;
  }
  if (exact_hessian && ipopt.hessian != "gauss-newton") {
    if (why) *why = "the exact Hessian and hessian = '" + ipopt.hessian + "' exclude each other";
    return false;
  }
  return true;
}

}  // namespace nmpc
