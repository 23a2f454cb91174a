// Private helpers for IsValid(): each names the field that is wrong.
#ifndef NMPC_SRC_COMMON_CHECK_H_
#define NMPC_SRC_COMMON_CHECK_H_

#include <cmath>
#include <sstream>
#include <string>

namespace nmpc::internal {

inline bool Fail(std::string* why, const std::string& what) {
  if (why != nullptr) *why = what;
  return false;
}

inline std::string Describe(const char* name, double value) {
  std::ostringstream s;
  s << name << " = " << value;
  return s.str();
}

inline bool CheckPositive(const char* name, double value, std::string* why) {
  if (std::isfinite(value) && value > 0.0) return true;
  return Fail(why, Describe(name, value) + " must be finite and > 0");
}

inline bool CheckNonNegative(const char* name, double value, std::string* why) {
  if (std::isfinite(value) && value >= 0.0) return true;
  return Fail(why, Describe(name, value) + " must be finite and >= 0");
}

inline bool CheckFinite(const char* name, double value, std::string* why) {
  if (std::isfinite(value)) return true;
  return Fail(why, Describe(name, value) + " must be finite");
}

}  // namespace nmpc::internal

#endif  // NMPC_SRC_COMMON_CHECK_H_
