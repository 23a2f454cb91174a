// Scalar helpers shared by code templated on double and ceres::Jet.
//
// Model code is written once for `T = double` and `T = ceres::Jet<double, N>`.
// These helpers give the few things that differ: the value part of a scalar
// (to branch on, e.g. a singular mass matrix) and a finiteness test that, for a
// Jet, also looks at the derivative part.
#ifndef NMPC_COMMON_SCALAR_H_
#define NMPC_COMMON_SCALAR_H_

#include <cmath>

#include <ceres/jet.h>

namespace nmpc {

inline double ValuePart(double x) { return x; }
template <typename T, int N>
double ValuePart(const ceres::Jet<T, N>& x) {
  return ValuePart(x.a);
}

inline bool IsFiniteScalar(double x) { return std::isfinite(x); }
template <typename T, int N>
bool IsFiniteScalar(const ceres::Jet<T, N>& x) {
  if (!IsFiniteScalar(x.a)) return false;
  for (int i = 0; i < N; ++i) {
    if (!IsFiniteScalar(x.v[i])) return false;
  }
  return true;
}

// True when every entry of an Eigen expression (double or Jet) is finite.
template <typename Derived>
bool AllFinite(const Derived& m) {
  for (int j = 0; j < m.cols(); ++j) {
    for (int i = 0; i < m.rows(); ++i) {
      if (!IsFiniteScalar(m(i, j))) return false;
    }
  }
  return true;
}

}  // namespace nmpc

#endif  // NMPC_COMMON_SCALAR_H_
