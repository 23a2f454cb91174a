// The optimal-control problem of ocp/problem.h solved by Ipopt, transcribed
// by multiple shooting into a sparse NLP (ipopt/sparse_nlp.h):
//
//   variables   w = (x_0, u_0, x_1, u_1, ..., x_{N-1}, u_{N-1}, x_N, s)
//   minimise    1/2 sum_k |r(x_k, u_k, p_k)|^2 + 1/2 |r_N(x_N, p_N)|^2
//               + sum_j (l1_j s_j + 1/2 l2_j s_j^2)
//   subject to  x_0 - x0 = 0                                  (nx equalities)
//               f(x_k, u_k, p_k) - x_{k+1} = 0,  k < N          (nx each)
//               hard input / state bounds     as bounds on u_k, x_k (k >= 1)
//               path h(x_k, u_k, p_k), terminal h_N(x_N, p_N),
//               and soft input / state rows   as general rows
//                 lo + m <= g + s_lo - s_hi <= hi - m,  s >= 0
// with one slack s per finite side of a soft row (constraints.h), m the
// back-off margin. The Jacobian and Hessian are block-sparse by stage, so
// MUMPS' work grows linearly with N.
//
// OcpIpoptOptions::transcription kCondensed instead keeps only the inputs
// and slacks as variables (single shooting, dense; see there).
//
// Hessian (OcpIpoptOptions::hessian):
//   kGaussNewton  sum_k J_k' J_k (+ l2 on the slacks): positive
//                 semidefinite, no curvature of residuals, dynamics or
//                 constraints (what the SQP uses);
//   kExact        the Lagrangian's: sum_k (J_k' J_k + sum_i r_i Hess r_i)
//                 + sum lambda_f Hess f + sum lambda_h Hess h (+ l2), by
//                 forward-over-forward second-order jets (SecondOrderJet
//                 below) through the problem's templated members.
// First derivatives come from ocp/stage_evaluator.h (ceres::Jet, or the
// problem's DynamicsJacobian and ResidualJacobian; the exact Hessian still
// runs Dynamics and Residual on SecondOrderJets).
//
//   nmpc::OcpConstraints<Unicycle> c;
//   c.BoundInput(0, -1.0, 1.0);
//   c.BoundPath(0, 0.0, INFINITY);                    // outside the obstacle
//   nmpc::OcpIpoptOptions o;
//   o.horizon = 20;
//   nmpc::OcpIpopt<Unicycle> solver(Unicycle{}, c, o);  // throws on bad set-up
//   for (;;) {
//     const nmpc::OcpSummary s = solver.Solve(x_measured);  // never throws
//     apply(solver.command());
//     solver.ShiftWarmStart();
//   }
//
// The problem's members are instantiated with double, ceres::Jet and
// SecondOrderJet (the latter even with kGaussNewton, the choice being made
// at run time): write them generic in T, with constants as T(c) or mixed
// with doubles, and math by unqualified calls (using std::sin; sin(x)).
// ceres' own nested Jet<Jet<double, N>, N> is not used because it accepts
// neither T(double) nor double * T, which every model in the tree writes.
//
// Ipopt allocates inside every solve: no no-allocation promise here.
#ifndef NMPC_IPOPT_OCP_IPOPT_H_
#define NMPC_IPOPT_OCP_IPOPT_H_

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Core>

#include "nmpc/ipopt/ipopt_solver.h"
#include "nmpc/ipopt/sparse_nlp.h"
#include "nmpc/ocp/constraints.h"
#include "nmpc/ocp/problem.h"
#include "nmpc/ocp/safe_command.h"
#include "nmpc/ocp/stage_evaluator.h"
#include "nmpc/ocp/summary.h"

namespace nmpc {

// ---------------------------------------------------------------------------
// A second-order forward-mode scalar: value a, gradient v and Hessian H
// with respect to N seeded inputs. Products propagate
//   (a, v, H)(b, w, K) = (ab, a w + b v, a K + b H + v w' + w v'),
// functions by the chain rule phi(a), phi' v, phi' H + phi'' v v'.
// Exact to rounding, as a nested Jet would be, at about the same cost
// (O(N^2) a operation). H is symmetric and kept as its lower triangle, row
// by row (h[i (i + 1) / 2 + j] = H(i, j), j <= i: Ipopt's order of a
// Hessian block), which does N (N + 1) / 2 of the N^2 entries' work;
// hessian() gives the whole matrix.
template <int N>
struct SecondOrderJet;

namespace ocp_ipopt_detail {
// The arithmetic, out of line on purpose: inlined into every operation of
// a model (an RK4 step has dozens) it tripled the compile time of a test
// file for no measurable run-time gain, the O(N^2) loops dominating a
// call. Plain loops rather than Eigen expressions, for the same reason.
// `out` may alias an argument.
template <int N>
EIGEN_DONT_INLINE void Axpby(double alpha, const SecondOrderJet<N>& x, double beta,
                             const SecondOrderJet<N>& y, SecondOrderJet<N>* out);
template <int N>
EIGEN_DONT_INLINE void Product(const SecondOrderJet<N>& x, const SecondOrderJet<N>& y,
                               SecondOrderJet<N>* out);
template <int N>
EIGEN_DONT_INLINE void Scale(const SecondOrderJet<N>& x, double s, SecondOrderJet<N>* out);
}  // namespace ocp_ipopt_detail

template <int N>
struct SecondOrderJet {
  static constexpr int kPacked = N * (N + 1) / 2;
  using Gradient = Eigen::Matrix<double, N, 1>;
  using Hessian = Eigen::Matrix<double, N, N>;
  using PackedHessian = Eigen::Matrix<double, kPacked, 1>;
  double a = 0.0;
  Gradient v = Gradient::Zero();
  PackedHessian h = PackedHessian::Zero();  // the lower triangle, row by row

  SecondOrderJet() = default;
  explicit SecondOrderJet(double value) : a(value) {}
  SecondOrderJet(double value, int k) : a(value) { v[k] = 1.0; }  // the k-th input
  SecondOrderJet(double value, const Gradient& g, const PackedHessian& packed)
      : a(value), v(g), h(packed) {}

  // The whole symmetric Hessian.
  Hessian hessian() const {
    Hessian H;
    for (int i = 0, p = 0; i < N; ++i) {
      for (int j = 0; j <= i; ++j, ++p) H(i, j) = H(j, i) = h[p];
    }
    return H;
  }

  SecondOrderJet& operator+=(const SecondOrderJet& y) {
    ocp_ipopt_detail::Axpby(1.0, *this, 1.0, y, this);
    return *this;
  }
  SecondOrderJet& operator-=(const SecondOrderJet& y) {
    ocp_ipopt_detail::Axpby(1.0, *this, -1.0, y, this);
    return *this;
  }
  SecondOrderJet& operator*=(const SecondOrderJet& y) {
    ocp_ipopt_detail::Product(*this, y, this);
    return *this;
  }
  SecondOrderJet& operator/=(const SecondOrderJet& y) { return *this = *this / y; }
  SecondOrderJet& operator+=(double s) {
    a += s;
    return *this;
  }
  SecondOrderJet& operator-=(double s) {
    a -= s;
    return *this;
  }
  SecondOrderJet& operator*=(double s) {
    ocp_ipopt_detail::Scale(*this, s, this);
    return *this;
  }
  SecondOrderJet& operator/=(double s) { return *this *= 1.0 / s; }
};

namespace ocp_ipopt_detail {
template <int N>
EIGEN_DONT_INLINE void Axpby(double alpha, const SecondOrderJet<N>& x, double beta,
                             const SecondOrderJet<N>& y, SecondOrderJet<N>* out) {
  out->a = alpha * x.a + beta * y.a;
  for (int i = 0; i < N; ++i) out->v[i] = alpha * x.v[i] + beta * y.v[i];
  const double *xh = x.h.data(), *yh = y.h.data();
  double* oh = out->h.data();
  for (int p = 0; p < SecondOrderJet<N>::kPacked; ++p) oh[p] = alpha * xh[p] + beta * yh[p];
}
template <int N>
EIGEN_DONT_INLINE void Scale(const SecondOrderJet<N>& x, double s, SecondOrderJet<N>* out) {
  out->a = s * x.a;
  for (int i = 0; i < N; ++i) out->v[i] = s * x.v[i];
  const double* xh = x.h.data();
  double* oh = out->h.data();
  for (int p = 0; p < SecondOrderJet<N>::kPacked; ++p) oh[p] = s * xh[p];
}
template <int N>
EIGEN_DONT_INLINE void Product(const SecondOrderJet<N>& x, const SecondOrderJet<N>& y,
                               SecondOrderJet<N>* out) {
  const double xa = x.a, ya = y.a;
  double xv[N], yv[N];
  for (int i = 0; i < N; ++i) {
    xv[i] = x.v[i];
    yv[i] = y.v[i];
  }
  const double *xh = x.h.data(), *yh = y.h.data();
  double* oh = out->h.data();
  for (int i = 0, p = 0; i < N; ++i) {
    for (int j = 0; j <= i; ++j, ++p) {
      oh[p] = xa * yh[p] + ya * xh[p] + xv[i] * yv[j] + yv[i] * xv[j];
    }
  }
  for (int i = 0; i < N; ++i) out->v[i] = xa * yv[i] + ya * xv[i];
  out->a = xa * ya;
}
// phi(x) from phi(a), phi'(a), phi''(a): (f, df v, df H + d2f v v').
template <int N>
EIGEN_DONT_INLINE SecondOrderJet<N> Chain(const SecondOrderJet<N>& x, double f, double df,
                                          double d2f) {
  SecondOrderJet<N> out;
  out.a = f;
  for (int i = 0; i < N; ++i) out.v[i] = df * x.v[i];
  for (int i = 0, p = 0; i < N; ++i) {
    for (int j = 0; j <= i; ++j, ++p) out.h[p] = df * x.h[p] + d2f * x.v[i] * x.v[j];
  }
  return out;
}
// phi(x, y) from its value and partial derivatives.
template <int N>
EIGEN_DONT_INLINE SecondOrderJet<N> Chain2(const SecondOrderJet<N>& x, const SecondOrderJet<N>& y,
                                           double f, double fx, double fy, double fxx,
                                           double fxy, double fyy) {
  SecondOrderJet<N> out;
  out.a = f;
  for (int i = 0; i < N; ++i) out.v[i] = fx * x.v[i] + fy * y.v[i];
  for (int i = 0, p = 0; i < N; ++i) {
    for (int j = 0; j <= i; ++j, ++p) {
      out.h[p] = fx * x.h[p] + fy * y.h[p] + fxx * x.v[i] * x.v[j] + fyy * y.v[i] * y.v[j] +
                 fxy * (x.v[i] * y.v[j] + y.v[i] * x.v[j]);
    }
  }
  return out;
}
}  // namespace ocp_ipopt_detail

template <int N>
SecondOrderJet<N> operator+(const SecondOrderJet<N>& x) {
  return x;
}
template <int N>
SecondOrderJet<N> operator-(const SecondOrderJet<N>& x) {
  SecondOrderJet<N> r;
  ocp_ipopt_detail::Scale(x, -1.0, &r);
  return r;
}
template <int N>
SecondOrderJet<N> operator+(const SecondOrderJet<N>& x, const SecondOrderJet<N>& y) {
  SecondOrderJet<N> r;
  ocp_ipopt_detail::Axpby(1.0, x, 1.0, y, &r);
  return r;
}
template <int N>
SecondOrderJet<N> operator-(const SecondOrderJet<N>& x, const SecondOrderJet<N>& y) {
  SecondOrderJet<N> r;
  ocp_ipopt_detail::Axpby(1.0, x, -1.0, y, &r);
  return r;
}
template <int N>
SecondOrderJet<N> operator+(SecondOrderJet<N> x, double s) {
  return x += s;
}
template <int N>
SecondOrderJet<N> operator+(double s, SecondOrderJet<N> x) {
  return x += s;
}
template <int N>
SecondOrderJet<N> operator-(SecondOrderJet<N> x, double s) {
  return x -= s;
}
template <int N>
SecondOrderJet<N> operator-(double s, const SecondOrderJet<N>& x) {
  SecondOrderJet<N> r = -x;
  return r += s;
}
template <int N>
SecondOrderJet<N> operator*(const SecondOrderJet<N>& x, const SecondOrderJet<N>& y) {
  SecondOrderJet<N> r;
  ocp_ipopt_detail::Product(x, y, &r);
  return r;
}
template <int N>
SecondOrderJet<N> operator*(const SecondOrderJet<N>& x, double s) {
  SecondOrderJet<N> r;
  ocp_ipopt_detail::Scale(x, s, &r);
  return r;
}
template <int N>
SecondOrderJet<N> operator*(double s, const SecondOrderJet<N>& x) {
  return x * s;
}
template <int N>
SecondOrderJet<N> operator/(const SecondOrderJet<N>& x, double s) {
  return x * (1.0 / s);
}
template <int N>
SecondOrderJet<N> operator/(double s, const SecondOrderJet<N>& x) {
  const double inv = 1.0 / x.a;
  return ocp_ipopt_detail::Chain(x, s * inv, -s * inv * inv, 2.0 * s * inv * inv * inv);
}
template <int N>
SecondOrderJet<N> operator/(const SecondOrderJet<N>& x, const SecondOrderJet<N>& y) {
  return x * (1.0 / y);
}

#define NMPC_SOJ_COMPARISON(op)                                                 \
  template <int N>                                                              \
  bool operator op(const SecondOrderJet<N>& x, const SecondOrderJet<N>& y) {    \
    return x.a op y.a;                                                          \
  }                                                                             \
  template <int N>                                                              \
  bool operator op(const SecondOrderJet<N>& x, double s) {                      \
    return x.a op s;                                                            \
  }                                                                             \
  template <int N>                                                              \
  bool operator op(double s, const SecondOrderJet<N>& x) {                      \
    return s op x.a;                                                            \
  }
NMPC_SOJ_COMPARISON(<)
NMPC_SOJ_COMPARISON(<=)
NMPC_SOJ_COMPARISON(>)
NMPC_SOJ_COMPARISON(>=)
NMPC_SOJ_COMPARISON(==)
NMPC_SOJ_COMPARISON(!=)
#undef NMPC_SOJ_COMPARISON

template <int N>
SecondOrderJet<N> sqrt(const SecondOrderJet<N>& x) {
  const double s = std::sqrt(x.a);
  return ocp_ipopt_detail::Chain(x, s, 0.5 / s, -0.25 / (s * x.a));
}
template <int N>
SecondOrderJet<N> cbrt(const SecondOrderJet<N>& x) {
  const double c = std::cbrt(x.a), d = c / (3.0 * x.a);
  return ocp_ipopt_detail::Chain(x, c, d, -2.0 * d / (3.0 * x.a));
}
template <int N>
SecondOrderJet<N> exp(const SecondOrderJet<N>& x) {
  const double e = std::exp(x.a);
  return ocp_ipopt_detail::Chain(x, e, e, e);
}
template <int N>
SecondOrderJet<N> log(const SecondOrderJet<N>& x) {
  const double inv = 1.0 / x.a;
  return ocp_ipopt_detail::Chain(x, std::log(x.a), inv, -inv * inv);
}
template <int N>
SecondOrderJet<N> sin(const SecondOrderJet<N>& x) {
  const double s = std::sin(x.a), c = std::cos(x.a);
  return ocp_ipopt_detail::Chain(x, s, c, -s);
}
template <int N>
SecondOrderJet<N> cos(const SecondOrderJet<N>& x) {
  const double s = std::sin(x.a), c = std::cos(x.a);
  return ocp_ipopt_detail::Chain(x, c, -s, -c);
}
template <int N>
SecondOrderJet<N> tan(const SecondOrderJet<N>& x) {
  const double t = std::tan(x.a), d = 1.0 + t * t;
  return ocp_ipopt_detail::Chain(x, t, d, 2.0 * t * d);
}
template <int N>
SecondOrderJet<N> asin(const SecondOrderJet<N>& x) {
  const double q = 1.0 / std::sqrt(1.0 - x.a * x.a);
  return ocp_ipopt_detail::Chain(x, std::asin(x.a), q, x.a * q * q * q);
}
template <int N>
SecondOrderJet<N> acos(const SecondOrderJet<N>& x) {
  const double q = 1.0 / std::sqrt(1.0 - x.a * x.a);
  return ocp_ipopt_detail::Chain(x, std::acos(x.a), -q, -x.a * q * q * q);
}
template <int N>
SecondOrderJet<N> atan(const SecondOrderJet<N>& x) {
  const double d = 1.0 / (1.0 + x.a * x.a);
  return ocp_ipopt_detail::Chain(x, std::atan(x.a), d, -2.0 * x.a * d * d);
}
template <int N>
SecondOrderJet<N> sinh(const SecondOrderJet<N>& x) {
  const double s = std::sinh(x.a), c = std::cosh(x.a);
  return ocp_ipopt_detail::Chain(x, s, c, s);
}
template <int N>
SecondOrderJet<N> cosh(const SecondOrderJet<N>& x) {
  const double s = std::sinh(x.a), c = std::cosh(x.a);
  return ocp_ipopt_detail::Chain(x, c, s, c);
}
template <int N>
SecondOrderJet<N> tanh(const SecondOrderJet<N>& x) {
  const double t = std::tanh(x.a), d = 1.0 - t * t;
  return ocp_ipopt_detail::Chain(x, t, d, -2.0 * t * d);
}
// abs: the derivative of the side of 0 that x is on (ceres::Jet's choice).
template <int N>
SecondOrderJet<N> abs(const SecondOrderJet<N>& x) {
  return x.a < 0.0 ? -x : x;
}
template <int N>
SecondOrderJet<N> fabs(const SecondOrderJet<N>& x) {
  return abs(x);
}
template <int N>
SecondOrderJet<N> pow(const SecondOrderJet<N>& x, double e) {
  const double p = std::pow(x.a, e - 2.0);
  return ocp_ipopt_detail::Chain(x, p * x.a * x.a, e * p * x.a, e * (e - 1.0) * p);
}
template <int N>
SecondOrderJet<N> pow(double b, const SecondOrderJet<N>& x) {
  const double p = std::pow(b, x.a), l = std::log(b);
  return ocp_ipopt_detail::Chain(x, p, p * l, p * l * l);
}
template <int N>
SecondOrderJet<N> pow(const SecondOrderJet<N>& x, const SecondOrderJet<N>& y) {
  return exp(y * log(x));
}
template <int N>
SecondOrderJet<N> atan2(const SecondOrderJet<N>& y, const SecondOrderJet<N>& x) {
  const double r2 = x.a * x.a + y.a * y.a, q = 1.0 / (r2 * r2);
  // d/dy = x / r2, d/dx = -y / r2; second partials from those.
  return ocp_ipopt_detail::Chain2(y, x, std::atan2(y.a, x.a), x.a / r2, -y.a / r2,
                                  -2.0 * x.a * y.a * q, (y.a * y.a - x.a * x.a) * q,
                                  2.0 * x.a * y.a * q);
}
template <int N>
SecondOrderJet<N> hypot(const SecondOrderJet<N>& x, const SecondOrderJet<N>& y) {
  return sqrt(x * x + y * y);
}
template <int N>
SecondOrderJet<N> fmax(const SecondOrderJet<N>& x, const SecondOrderJet<N>& y) {
  return x.a < y.a ? y : x;
}
template <int N>
SecondOrderJet<N> fmin(const SecondOrderJet<N>& x, const SecondOrderJet<N>& y) {
  return y.a < x.a ? y : x;
}
template <int N>
bool isfinite(const SecondOrderJet<N>& x) {
  return std::isfinite(x.a) && x.v.allFinite() && x.h.allFinite();
}
template <int N>
bool isnan(const SecondOrderJet<N>& x) {
  return std::isnan(x.a) || x.v.hasNaN() || x.h.hasNaN();
}
// common/scalar.h's helpers, so that models that branch on a value work.
template <int N>
double ValuePart(const SecondOrderJet<N>& x) {
  return x.a;
}
template <int N>
bool IsFiniteScalar(const SecondOrderJet<N>& x) {
  return isfinite(x);
}

}  // namespace nmpc

namespace Eigen {
template <int N>
struct NumTraits<nmpc::SecondOrderJet<N>> {
  using Real = nmpc::SecondOrderJet<N>;
  using NonInteger = Real;
  using Nested = Real;
  using Literal = Real;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    ReadCost = 1,
    AddCost = 1,
    MulCost = 3
  };
  static Real epsilon() { return Real(std::numeric_limits<double>::epsilon()); }
  static Real dummy_precision() { return Real(1e-12); }
  static Real highest() { return Real(std::numeric_limits<double>::max()); }
  static Real lowest() { return Real(-std::numeric_limits<double>::max()); }
  static int digits10() { return NumTraits<double>::digits10(); }
};
template <typename BinaryOp, int N>
struct ScalarBinaryOpTraits<nmpc::SecondOrderJet<N>, double, BinaryOp> {
  using ReturnType = nmpc::SecondOrderJet<N>;
};
template <typename BinaryOp, int N>
struct ScalarBinaryOpTraits<double, nmpc::SecondOrderJet<N>, BinaryOp> {
  using ReturnType = nmpc::SecondOrderJet<N>;
};
}  // namespace Eigen

namespace nmpc {

namespace internal {
// The Hessians' accumulations by plain loops (Eigen expressions here
// instantiated dozens of class templates per problem for no speed: the
// Hessian's cost is the second-order jets, and Ipopt's factorisation).
// Each H below is a symmetric matrix packed as SecondOrderJet's h is.
// H += w_h Hess r + w_v grad r grad r'.
template <int N>
void AddCurvature(double w_h, double w_v, const SecondOrderJet<N>& r,
                  typename SecondOrderJet<N>::PackedHessian* H) {
  for (int i = 0, p = 0; i < N; ++i) {
    for (int j = 0; j <= i; ++j, ++p) (*H)[p] += w_h * r.h[p] + w_v * (r.v[i] * r.v[j]);
  }
}
// H += w Hess r.
template <int N>
void AddCurvature(double w, const SecondOrderJet<N>& r,
                  typename SecondOrderJet<N>::PackedHessian* H) {
  for (int p = 0; p < SecondOrderJet<N>::kPacked; ++p) (*H)[p] += w * r.h[p];
}
// The lower triangle of H's leading M x M block, row by row (Ipopt's
// Hessian values of one block: the packing's first M (M + 1) / 2 entries),
// to *out; false when an entry is not finite.
template <int M, int P>
bool PutLowerTriangle(const Eigen::Matrix<double, P, 1>& H, double** out) {
  static_assert(M * (M + 1) / 2 <= P, "PutLowerTriangle: the block must fit in H");
  bool finite = true;
  for (int p = 0; p < M * (M + 1) / 2; ++p) {
    finite = finite && std::isfinite(H[p]);
    *(*out)++ = H[p];
  }
  return finite;
}
// The lower triangle of sigma J'J to *out, J = [J1 J2] (R rows; J1 of N1
// columns, J2 of N - N1, each column-major).
template <int R, int N1, int N>
void PutGaussNewton(double sigma, const double* J1, const double* J2, double** out) {
  auto column = [&](int c) { return c < N1 ? J1 + c * R : J2 + (c - N1) * R; };
  for (int i = 0; i < N; ++i) {
    for (int j = 0; j <= i; ++j) {
      const double *a = column(i), *b = column(j);
      double sum = 0.0;
      for (int r = 0; r < R; ++r) sum += a[r] * b[r];
      *(*out)++ = sigma * sum;
    }
  }
}
}  // namespace internal

struct OcpIpoptOptions {
  // Intervals N of the horizon (the NLP has (N + 1) kNx + N kNu variables
  // plus slacks). 10: a short default; choose it from the problem's time
  // scale.
  int horizon = 10;
  // Ipopt's settings (tolerance 1e-8, 100 iterations, 1 s of CPU, warm start
  // with pushes 1e-9 and mu 1e-6, ...: ipopt_solver.h). ipopt.hessian
  // "gauss-newton" (default) passes the Hessian chosen below to Ipopt;
  // "limited-memory" makes Ipopt use its L-BFGS instead and ignores it.
  IpoptOptions ipopt;
  // kGaussNewton (default): J'J, cheap and convex, as the SQP; converges
  // linearly where the residuals or the active constraints are curved.
  // kExact: the Lagrangian's Hessian (see the top of this file); fewer
  // iterations on curved problems, about (kNx + kNu) times the cost of a
  // Jacobian to evaluate.
  enum class Hessian { kGaussNewton, kExact };
  Hessian hessian = Hessian::kGaussNewton;
  // kMultipleShooting (default): the transcription at the top of this file,
  // sparse, its work linear in N. kCondensed: single shooting, the inputs
  // (and slacks) the only variables, the states simulated from x0 with
  // their sensitivities; hard state bounds become rows, every row is dense
  // in the inputs before it, and the Hessian (Gauss-Newton only) is dense
  // in the N kNu inputs: fewer variables for Ipopt's linear algebra at
  // short horizons, work growing with N^3 (docs/ocp.md).
  enum class Transcription { kMultipleShooting, kCondensed };
  Transcription transcription = Transcription::kMultipleShooting;
  // ShiftWarmStart moves Ipopt's multipliers with the variables (true,
  // default), or keeps them where the last solve left them (false, as
  // IpoptNmpc's warm start does). Measured on the paper's torque-limited
  // problem (OcpIpoptNmpc, 1000 steps at 10 %): kept, 3.92 Ipopt iterations
  // a step condensed and 5.28 by multiple shooting; moved, 4.08 and 5.65.
  bool shift_multipliers = true;
  // kCondensed: after each solve, the dynamics' multipliers by the adjoint
  // recursion (true, default). It needs the Jacobians at the returned
  // point, a pass more where Ipopt moved its solution back onto a bound it
  // had relaxed. False leaves dynamics_multiplier() zero after every
  // kCondensed solve (the bounds' and rows' multipliers are still Ipopt's).
  // Multiple shooting has them from Ipopt and ignores this.
  bool dynamics_multipliers = true;
  // The command after a failed solve (command()), as SqpOptions::fallback:
  // if set and it returns true with a finite input, that input; otherwise
  // the first input of the start the solve began from (the previous
  // solution, shifted, or the user's guess); clipped to the hard input
  // bounds (safe_command.h). Called with the measured state; must not throw.
  OcpFallback fallback;

  bool IsValid(std::string* why) const {
    auto fail = [why](const std::string& w) {
      if (why) *why = w;
      return false;
    };
    if (horizon < 1) return fail("horizon (" + std::to_string(horizon) + ") must be >= 1");
    if (hessian != Hessian::kGaussNewton && hessian != Hessian::kExact) {
      return fail("hessian must be kGaussNewton or kExact");
    }
    if (transcription != Transcription::kMultipleShooting &&
        transcription != Transcription::kCondensed) {
      return fail("transcription must be kMultipleShooting or kCondensed");
    }
    if (transcription == Transcription::kCondensed && hessian == Hessian::kExact) {
      return fail("hessian kExact needs transcription kMultipleShooting (kCondensed has the "
                  "Gauss-Newton Hessian only)");
    }
    std::string w;
    if (!ipopt.IsValid(&w)) return fail("ipopt." + w);
    return true;
  }
};

template <class Problem>
class OcpIpopt {
 public:
  using Traits = OcpTraits<Problem>;
  static constexpr int kNx = Traits::kNx, kNu = Traits::kNu, kNr = Traits::kNr,
                       kNrN = Traits::kNrN, kNh = Traits::kNh, kNhN = Traits::kNhN;
  static constexpr int kNw = kNx + kNu;  // variables of one stage
  static_assert(ocp_detail::HasDynamics<Problem, SecondOrderJet<kNw>>::value &&
                    ocp_detail::HasResidual<Problem, SecondOrderJet<kNw>>::value,
                "OcpIpopt calls Dynamics and Residual with its second-order Jets (the exact "
                "Hessian, OcpIpoptOptions::hessian): write them as templates on the scalar T");
  using State = typename Traits::State;
  using Input = typename Traits::Input;
  using Parameter = typename Traits::Parameter;
  using Evaluator = StageEvaluator<Problem>;
  using Path = typename Evaluator::Path;          // kNh entries (1 if none)
  using Terminal = typename Evaluator::Terminal;  // kNhN entries (1 if none)

  // Throws std::invalid_argument with the options' or the constraints'
  // IsValid text, std::runtime_error when Ipopt cannot be initialised.
  OcpIpopt(const Problem& problem, const OcpConstraints<Problem>& constraints,
           const OcpIpoptOptions& options)
      : options_(Validated(options, constraints)),
        nlp_(MakeNlp(problem, constraints, options_)),
        solver_(options_.ipopt),
        w_(Eigen::VectorXd::Zero(nlp_->structure().n())),
        input_box_(InputBox<kNu>::Of(constraints)) {
    const int N = options_.horizon;
    states_.assign(N + 1, State::Zero());
    inputs_.assign(N, Input::Zero());
    multipliers_.Resize(N);
    command_ = input_box_.Clip(Input::Zero());
  }
  OcpIpopt(const OcpIpopt&) = delete;
  OcpIpopt& operator=(const OcpIpopt&) = delete;

  int horizon() const { return options_.horizon; }
  const OcpIpoptOptions& options() const { return options_; }
  const Problem& problem() const { return nlp_->problem(); }

  // p_k for stage k = 0 .. N (N: the terminal stage); zero until set.
  // Throws std::out_of_range for another k.
  void SetParameter(int stage, const Parameter& p) {
    if (stage < 0 || stage > options_.horizon) {
      throw std::out_of_range("OcpIpopt::SetParameter: stage " + std::to_string(stage) +
                              " outside 0 .. " + std::to_string(options_.horizon));
    }
    nlp_->SetParameter(stage, p);
  }

  // The start of the next solve: x_0 .. x_N and u_0 .. u_{N-1} (x_0 is then
  // replaced by the measurement; kCondensed reads only x_0, until the
  // measurement, and simulates the rest). Forgets the multipliers. Throws
  // std::invalid_argument for wrong sizes.
  void SetInitialGuess(const std::vector<State>& x, const std::vector<Input>& u) {
    const int N = options_.horizon;
    if (static_cast<int>(x.size()) != N + 1 || static_cast<int>(u.size()) != N) {
      throw std::invalid_argument("OcpIpopt::SetInitialGuess: needs N + 1 = " +
                                  std::to_string(N + 1) + " states and N = " + std::to_string(N) +
                                  " inputs");
    }
    w_.setZero();
    nlp_->Pack(x, u, &w_);
    have_guess_ = true;
    solver_.ResetWarmStart();
    UnpackPrimal();
  }

  // One solve from the measured x0. Never throws. Warm-starts from the last
  // solution (shifted if ShiftWarmStart was called) or the user's guess; the
  // first time without either from u = 0 and the states simulated from x0
  // (from where the simulation fails: all at x0, or for kCondensed the last
  // state simulated). On a failure (IsFailure) the states and inputs keep
  // the start they had; for kCondensed the start's inputs, and its states
  // simulated from this solve's x0 (what Ipopt started from), and
  // command() is the safe command. A non-finite x0 or parameter fails at
  // once (kInvalidInput), without calling Ipopt.
  // Summary: iterations are Ipopt's (qp_iterations and qp_time stay 0);
  // stationarity and complementarity are Ipopt's final unscaled ones;
  // equality (x_0, the defects and rows with lo = hi; kCondensed has the
  // last only, its states are simulated), inequality (rows with their slacks, and variable bounds)
  // and max_soft_violation (of a soft row's enforced bound, slacks not
  // counted) are computed at the returned point; evaluations count passes
  // over the horizon and linearization_time the time spent in them
  // (values, Jacobians, Hessians).
  OcpSummary Solve(const State& x0) {
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    OcpSummary s;
    if (!x0.allFinite()) {
      s.status = Status::kInvalidInput;
      s.message = "x0 is not finite";
      command_ = input_box_.SafeCommand(inputs_[0], options_.fallback, x0.data());
      return s;
    }
    if (!nlp_->ParametersFinite()) {
      s.status = Status::kInvalidInput;
      s.message = "non-finite parameter";
      command_ = input_box_.SafeCommand(inputs_[0], options_.fallback, x0.data());
      return s;
    }
    nlp_->ResetCounters();  // a cold start's pass is this solve's
    nlp_->SetMeasurement(x0, &w_);
    if (!have_guess_) {
      nlp_->ColdStart(x0, &w_);
      UnpackPrimal();  // what state() and input() keep if this solve fails
    }
    nlp_->InitialiseSlacks(&w_);
    Eigen::VectorXd w = w_;
    const SparseIpoptSolver::Result r = solver_.Solve(nlp_.get(), &w);
    s.status = r.status;
    s.message = r.message;
    s.iterations = r.iterations;
    if (!IsFailure(r.status)) {
      w_ = w;
      have_guess_ = true;
      // The multipliers first: a pass with Jacobians they may need at w
      // serves the states too.
      if (solver_.has_multipliers()) {
        nlp_->UnpackMultipliers(solver_.multipliers(), w_, &multipliers_);
      }
      UnpackPrimal();
      s.cost = r.cost;
      s.stationarity = r.dual_infeasibility;
      s.complementarity = r.complementarity;
      nlp_->Residuals(w_, &s.equality, &s.inequality, &s.max_soft_violation);
      command_ = input_box_.Clip(inputs_[0]);
    }
    if (!IsFailure(s.status) && !command_.allFinite()) {
      s.status = Status::kSolverFailure;
      s.message = "Ipopt returned a non-finite input";
    }
    if (IsFailure(s.status)) {
      if (SimulatesStates()) states_stale_ = true;  // simulated from x0 when asked
      command_ = input_box_.SafeCommand(inputs_[0], options_.fallback, x0.data());
    }
    s.evaluations = nlp_->evaluations();
    s.linearization_time = nlp_->evaluation_time();
    s.total_time = std::chrono::duration<double>(Clock::now() - t0).count();
    return s;
  }

  // The solution (or the start, before a solve): x_k for k = 0 .. N, u_k
  // for k = 0 .. N-1 (std::out_of_range otherwise).
  // After ShiftWarmStart, and after a failed solve, kCondensed simulates
  // the states at the first call, from the predicted x_1 (after the shift)
  // or from the failed solve's x0, with the parameters set by then: a loop
  // that does not ask pays nothing. So a const call may evaluate the model
  // and change the transcription's cache: not safe from two threads at
  // once, nor beside a Solve.
  const State& state(int k) const {
    if (states_stale_) {
      nlp_->Unpack(w_, &states_, nullptr);
      states_stale_ = false;
    }
    return states_.at(k);
  }
  const Input& input(int k) const { return inputs_.at(k); }
  // What to apply after the last solve: u_0 of the solution clipped to the
  // hard input bounds (Ipopt may relax a bound by its bound_relax_factor), or
  // after a failure (IsFailure) the safe command (OcpIpoptOptions::
  // fallback). Always finite; before any solve, zero clipped to the bounds.
  const Input& command() const { return command_; }

  // Moves the start of the next solve one stage on: x_k <- x_{k+1},
  // u_k <- u_{k+1}, u_{N-1} repeated, x_N <- f(x_N, u_{N-1}, p_N) (or
  // repeated if that fails); the slacks alike, and the multipliers unless
  // OcpIpoptOptions::shift_multipliers is false (the last stage's kept).
  // kCondensed simulates the states from the predicted x_1 with the
  // shifted inputs (the same states, but for parameters that differ
  // between stages), when state() first asks. Does nothing before the
  // first solve or guess.
  void ShiftWarmStart() {
    if (!have_guess_) return;
    Eigen::VectorXd shifted = nlp_->ShiftPrimal(w_);
    w_ = shifted;
    if (solver_.has_multipliers() && options_.shift_multipliers) {
      SparseIpoptSolver::Multipliers m = solver_.multipliers();
      nlp_->ShiftMultipliers(&m);
      solver_.SetMultipliers(m);
    }
    nlp_->Unpack(w_, nullptr, &inputs_);
    if (SimulatesStates()) {
      states_stale_ = true;  // simulated when state() asks
    } else {
      nlp_->Unpack(w_, &states_, nullptr);  // multiple shooting: a copy
    }
  }

  // Multipliers of the last solve, numbered as SqpSolver's: the gradient in
  // (x, u) of
  //   cost + pi_0'(x0 - x_0) + sum_k pi_{k+1}'(f(x_k, u_k, p_k) - x_{k+1})
  //        + sum mu' g
  // vanishes, g running over the inequality rows, mu > 0 where the upper
  // side is active and mu < 0 where the lower is (for hard input and state
  // bounds mu = z_upper - z_lower of Ipopt; for soft rows, and for
  // kCondensed's state rows, the row's). kCondensed has no dynamics rows:
  // its pi come from the adjoint recursion of that gradient in x at the
  // solution (zero with OcpIpoptOptions::dynamics_multipliers false). Zero
  // before a solve.
  const State& dynamics_multiplier(int k) const { return multipliers_.dynamics.at(k); }  // k <= N
  const Input& input_bound_multiplier(int k) const { return multipliers_.input.at(k); }  // k < N
  // k = 1 .. N (k = 0 is the measurement; its entry stays zero).
  const State& state_bound_multiplier(int k) const { return multipliers_.state.at(k); }
  const Path& path_multiplier(int k) const { return multipliers_.path.at(k); }  // k < N
  const Terminal& terminal_multiplier() const { return multipliers_.terminal; }

  // The transcription, for inspection and tests: the NLP Ipopt solves (its
  // evaluation functions can be called at any point; they use the
  // parameters and measurement last set) and where x_k, u_k sit in its
  // variables (state_index: -1 for kCondensed, whose states are not
  // variables).
  SparseNlp& nlp() { return *nlp_; }
  int state_index(int k) const { return nlp_->StateColumn(k); }
  int input_index(int k) const { return nlp_->InputColumn(k); }

 private:
  using StateMatrix = typename Traits::StateMatrix;
  using InputMatrix = typename Traits::InputMatrix;
  using Multipliers = SparseIpoptSolver::Multipliers;

  // kCondensed: the inputs are the variables, and the states a simulation
  // of them (no state columns).
  bool SimulatesStates() const {
    return options_.transcription == OcpIpoptOptions::Transcription::kCondensed;
  }

  static const OcpIpoptOptions& Validated(const OcpIpoptOptions& o,
                                          const OcpConstraints<Problem>& c) {
    std::string why;
    if (!o.IsValid(&why)) throw std::invalid_argument("OcpIpoptOptions: " + why);
    if (!c.IsValid(&why)) throw std::invalid_argument("OcpConstraints: " + why);
    return o;
  }

  struct StageMultipliers {
    std::vector<State> dynamics;  // N + 1
    std::vector<Input> input;     // N
    std::vector<State> state;     // N + 1
    std::vector<Path> path;       // N
    Terminal terminal;
    void Resize(int N) {
      dynamics.assign(N + 1, State::Zero());
      input.assign(N, Input::Zero());
      state.assign(N + 1, State::Zero());
      path.assign(N, Path::Zero());
      terminal.setZero();
    }
  };

  // A general inequality row: anything but x_0 = x0 and the defects.
  enum class Kind { kPath, kInput, kState, kTerminal };
  struct Row {
    Kind kind;
    int stage, index;   // stage k and entry i of u_k, x_k, h_k or h_N
    int row;            // in g
    int slack_lo = -1, slack_hi = -1;  // columns, or -1
    bool soft = false;
    double lo, hi;      // enforced (margins applied)
  };
  struct Slack {
    int column;
    double l1, l2;
  };

  // The rows and slacks of both transcriptions, and what they do alike
  // with them. A row's value before its slacks, `raw(row)`, is the
  // transcription's.
  struct RowSet {
    std::vector<Row> rows;  // in stage order
    std::vector<Slack> slacks;

    // The rows of `c` stage by stage, numbered from *row, their slacks'
    // columns from *column; `stage_start(k)` runs first at each stage k < N
    // (for the defects' rows); hard state bounds become rows when
    // `hard_state_rows` (else they are variable bounds).
    template <class StageStart>
    void Build(const OcpConstraints<Problem>& c, int N, bool hard_state_rows, int* row,
               int* column, StageStart stage_start) {
      auto add = [&](Kind kind, int k, int i, const InequalityBound& b) {
        Row r;
        r.kind = kind;
        r.stage = k;
        r.index = i;
        r.row = (*row)++;
        r.soft = b.soft;
        r.lo = b.enforced_lo();
        r.hi = b.enforced_hi();
        if (b.soft && std::isfinite(r.lo)) {
          r.slack_lo = (*column)++;
          slacks.push_back({r.slack_lo, b.l1, b.l2});
        }
        if (b.soft && std::isfinite(r.hi)) {
          r.slack_hi = (*column)++;
          slacks.push_back({r.slack_hi, b.l1, b.l2});
        }
        rows.push_back(r);
      };
      for (int k = 0; k <= N; ++k) {
        if (k < N) {
          stage_start(k);
          for (int i = 0; i < kNh; ++i) {
            if (c.path()[i].active()) add(Kind::kPath, k, i, c.path()[i]);
          }
          for (int i = 0; i < kNu; ++i) {
            if (c.input()[i].active() && c.input()[i].soft) add(Kind::kInput, k, i, c.input()[i]);
          }
        }
        if (k >= 1) {
          for (int i = 0; i < kNx; ++i) {
            const InequalityBound& b = c.state()[i];
            if (b.active() && (b.soft || hard_state_rows)) add(Kind::kState, k, i, b);
          }
        }
        if (k == N) {
          for (int i = 0; i < kNhN; ++i) {
            if (c.terminal()[i].active()) add(Kind::kTerminal, k, i, c.terminal()[i]);
          }
        }
      }
    }

    // The rows' bounds in g, the slacks' lower bound 0 on x.
    void SetBounds(SparseNlpStructure* s) const {
      for (const Slack& v : slacks) s->x_lower[v.column] = 0.0;
      for (const Row& r : rows) {
        s->g_lower[r.row] = r.lo;
        s->g_upper[r.row] = r.hi;
      }
    }
    void PushSlackJacobian(const Row& r, SparseNlpStructure* s) const {
      for (int col : {r.slack_lo, r.slack_hi}) {
        if (col < 0) continue;
        s->jacobian_rows.push_back(r.row);
        s->jacobian_cols.push_back(col);
      }
    }
    static void PutSlackJacobian(const Row& r, double** out) {
      if (r.slack_lo >= 0) *(*out)++ = 1.0;
      if (r.slack_hi >= 0) *(*out)++ = -1.0;
    }
    void PushSlackHessian(SparseNlpStructure* s) const {
      for (const Slack& v : slacks) {
        if (v.l2 <= 0.0) continue;
        s->hessian_rows.push_back(v.column);
        s->hessian_cols.push_back(v.column);
      }
    }
    void PutSlackHessian(double sigma, double** out) const {
      for (const Slack& v : slacks) {
        if (v.l2 > 0.0) *(*out)++ = sigma * v.l2;
      }
    }
    double SlackCost(const double* x) const {
      double c = 0.0;
      for (const Slack& v : slacks) c += v.l1 * x[v.column] + 0.5 * v.l2 * x[v.column] * x[v.column];
      return c;
    }
    void SlackGradient(const double* x, double* grad) const {
      for (const Slack& v : slacks) grad[v.column] = v.l1 + v.l2 * x[v.column];
    }
    template <class Raw>
    void PutValues(Raw raw, const double* x, double* g) const {
      for (const Row& r : rows) {
        double v = raw(r);
        if (r.slack_lo >= 0) v += x[r.slack_lo];
        if (r.slack_hi >= 0) v -= x[r.slack_hi];
        g[r.row] = v;
      }
    }
    // Slacks set to the violation at w (what the optimum has when the row
    // is violated), so that the start is feasible in them: zero, then
    // prepare() evaluates the transcription at that w (false: left at zero)
    // and `raw` gives the rows' values there.
    template <class Prepare, class Raw>
    void InitialiseSlacks(Prepare prepare, Raw raw, Eigen::VectorXd* w) const {
      if (slacks.empty()) return;
      for (const Slack& s : slacks) (*w)[s.column] = 0.0;
      if (!prepare()) return;
      for (const Row& r : rows) {
        const double v = raw(r);
        if (r.slack_lo >= 0) (*w)[r.slack_lo] = std::max(0.0, r.lo - v);
        if (r.slack_hi >= 0) (*w)[r.slack_hi] = std::max(0.0, v - r.hi);
      }
    }
    template <class Raw>
    double SoftViolation(Raw raw) const {
      double worst = 0.0;
      for (const Row& r : rows) {
        if (!r.soft) continue;
        const double v = raw(r);
        worst = std::max({worst, r.lo - v, v - r.hi});
      }
      return worst;
    }
    // Each row's and slack's source in the shifted start: the same row one
    // stage later, where there is one.
    void ShiftSources(std::vector<int>* column_source, std::vector<int>* row_source) const {
      std::map<std::tuple<int, int, int>, const Row*> by_key;
      for (const Row& r : rows) by_key[{static_cast<int>(r.kind), r.stage, r.index}] = &r;
      for (const Row& r : rows) {
        auto next = by_key.find({static_cast<int>(r.kind), r.stage + 1, r.index});
        if (next == by_key.end()) continue;
        (*row_source)[r.row] = next->second->row;
        if (r.slack_lo >= 0) (*column_source)[r.slack_lo] = next->second->slack_lo;
        if (r.slack_hi >= 0) (*column_source)[r.slack_hi] = next->second->slack_hi;
      }
    }
    // The rows' multipliers into *out.
    void PutMultipliers(const Eigen::VectorXd& lambda, StageMultipliers* out) const {
      for (const Row& r : rows) {
        const double mu = lambda[r.row];
        switch (r.kind) {
          case Kind::kPath:
            out->path[r.stage][r.index] = mu;
            break;
          case Kind::kInput:
            out->input[r.stage][r.index] = mu;
            break;
          case Kind::kState:
            out->state[r.stage][r.index] = mu;
            break;
          case Kind::kTerminal:
            out->terminal[r.index] = mu;
            break;
        }
      }
    }
  };

  // Equality residual (rows with g_lower = g_upper) and inequality
  // violation of the other rows and of the variable bounds.
  static void Violations(const SparseNlpStructure& s, const Eigen::VectorXd& g,
                         const Eigen::VectorXd& w, double* equality, double* inequality) {
    for (int j = 0; j < s.m(); ++j) {
      const double v = std::max({0.0, s.g_lower[j] - g[j], g[j] - s.g_upper[j]});
      if (s.g_lower[j] == s.g_upper[j]) {
        *equality = std::max(*equality, std::abs(g[j] - s.g_lower[j]));
      } else {
        *inequality = std::max(*inequality, v);
      }
    }
    for (int i = 0; i < s.n(); ++i) {
      *inequality = std::max({*inequality, s.x_lower[i] - w[i], w[i] - s.x_upper[i]});
    }
  }
  // Multipliers moved to their sources (ShiftSources).
  static void ShiftBySources(const std::vector<int>& column_source,
                             const std::vector<int>& row_source, Multipliers* m) {
    Eigen::VectorXd lambda(row_source.size()), zl(column_source.size()), zu(column_source.size());
    for (size_t j = 0; j < row_source.size(); ++j) lambda[j] = m->lambda[row_source[j]];
    for (size_t i = 0; i < column_source.size(); ++i) {
      zl[i] = m->z_lower[column_source[i]];
      zu[i] = m->z_upper[column_source[i]];
    }
    m->lambda = lambda;
    m->z_lower = zl;
    m->z_upper = zu;
  }

  // One stage's values and first derivatives.
  struct StageData {
    State x_next;
    typename Evaluator::Residual r;
    Path h;
    StateMatrix A;
    InputMatrix B;
    typename Evaluator::ResidualX Jx;
    typename Evaluator::ResidualU Ju;
    typename Evaluator::PathX Hx;
    typename Evaluator::PathU Hu;
  };

  // A transcription's evaluation at its last point: Prepare(x, ...) runs
  // `evaluate` (a pass over the horizon, with first derivatives when asked;
  // counted and timed) unless what is asked is cached for x, compared by
  // its first `compared` entries (the variables the stages depend on; the
  // slacks are not). Calls from outside Ipopt are safe too: x itself is
  // compared, Ipopt's new_x is not trusted.
  struct PointCache {
    Eigen::VectorXd x;
    bool valid = false, have_values = false, have_derivatives = false, failed = false;
    // Whether the cache is at the point whose first `compared` entries are
    // `at`, and (HasValuesAt) holds a pass that succeeded there.
    bool At(const double* at, int compared) const {
      return valid && std::equal(at, at + compared, x.data());
    }
    bool HasValuesAt(const double* at, int compared) const {
      return At(at, compared) && have_values && !failed;
    }
    template <class Evaluate>
    bool Prepare(const double* at, int n, int compared, bool derivatives, int* evaluations,
                 double* time, Evaluate evaluate) {
      if (!At(at, compared)) {
        x = Eigen::Map<const Eigen::VectorXd>(at, n);
        valid = true;
        have_values = have_derivatives = failed = false;
      }
      if (failed) return false;
      if (have_derivatives || (have_values && !derivatives)) return true;
      const auto t0 = std::chrono::steady_clock::now();
      const bool ok = evaluate();
      ++*evaluations;
      *time += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (!ok) {
        failed = true;
        return false;
      }
      have_values = true;
      have_derivatives = derivatives;
      return true;
    }
  };

  // 1/2 sum_k |r_k|^2 + 1/2 |r_N|^2 + the slacks' price, from a pass.
  template <class Terminal>
  static double Cost(const std::vector<StageData>& stages, const Terminal& rN, const RowSet& rows,
                     const double* x) {
    double c = 0.0;
    for (const StageData& d : stages) c += 0.5 * d.r.squaredNorm();
    if constexpr (kNrN > 0) c += 0.5 * rN.squaredNorm();
    return c + rows.SlackCost(x);
  }

  // Summary's equality, inequality and max_soft_violation at w, from the
  // transcription's g (false: not evaluated) and its rows' raw values.
  template <class EvalG, class Raw>
  static void ResidualsAt(const SparseNlpStructure& s, const RowSet& rows, const Eigen::VectorXd& w,
                          EvalG eval_g, Raw raw, double* equality, double* inequality,
                          double* soft_violation) {
    *equality = *inequality = *soft_violation = 0.0;
    Eigen::VectorXd g(s.m());
    if (!eval_g(g.data())) {
      *equality = *inequality = *soft_violation = std::numeric_limits<double>::infinity();
      return;
    }
    Violations(s, g, w, equality, inequality);
    *soft_violation = rows.SoftViolation(raw);
  }

  // What OcpIpopt asks of a transcription, besides the NLP Ipopt solves.
  class Nlp : public SparseNlp {
   public:
    virtual const Problem& problem() const = 0;
    virtual void SetParameter(int stage, const Parameter& p) = 0;
    // The measurement: x_0's equality (multiple shooting, also written to
    // *w) or the simulation's start (condensed).
    virtual void SetMeasurement(const State& x0, Eigen::VectorXd* w) = 0;
    // u = 0, the states (if variables) simulated from x0.
    virtual void ColdStart(const State& x0, Eigen::VectorXd* w) = 0;
    virtual void Pack(const std::vector<State>& x, const std::vector<Input>& u,
                      Eigen::VectorXd* w) = 0;
    // x_0 .. x_N and u_0 .. u_{N-1} of w; either may be null (not asked).
    virtual void Unpack(const Eigen::VectorXd& w, std::vector<State>* x,
                        std::vector<Input>* u) = 0;
    virtual Eigen::VectorXd ShiftPrimal(const Eigen::VectorXd& w) = 0;
    // Each multiplier from its source (row_source_, column_source_).
    virtual void ShiftMultipliers(Multipliers* m) const {
      if (m->lambda.size() != s_.m() || m->z_lower.size() != s_.n()) return;
      ShiftBySources(column_source_, row_source_, m);
    }
    virtual void UnpackMultipliers(const Multipliers& m, const Eigen::VectorXd& w,
                                   StageMultipliers* out) = 0;
    virtual int StateColumn(int k) const = 0;  // -1: not a variable
    virtual int InputColumn(int k) const = 0;

    const SparseNlpStructure& structure() const override { return s_; }
    void InitialiseSlacks(Eigen::VectorXd* w) {
      rows_.InitialiseSlacks([&] { return Prepare(w->data(), false); },
                             [&](const Row& r) { return RawValue(r, w->data()); }, w);
    }
    // Summary's equality, inequality and max_soft_violation at w.
    void Residuals(const Eigen::VectorXd& w, double* equality, double* inequality,
                   double* soft_violation) {
      ResidualsAt(
          s_, rows_, w, [&](double* g) { return EvalG(w.data(), true, g); },
          [&](const Row& r) { return RawValue(r, w.data()); }, equality, inequality,
          soft_violation);
    }

    int evaluations() const { return evaluations_; }
    double evaluation_time() const { return evaluation_time_; }
    bool ParametersFinite() const {
      for (const Parameter& p : parameters_) {
        if (!p.allFinite()) return false;
      }
      return true;
    }
    void ResetCounters() {
      evaluations_ = 0;
      evaluation_time_ = 0.0;
    }

   protected:
    // Every stage's values (and first derivatives) at x, cached; a row's
    // value before its slacks there.
    virtual bool Prepare(const double* x, bool derivatives) = 0;
    virtual double RawValue(const Row& r, const double* x) const = 0;
    // w with each variable taken from its source.
    Eigen::VectorXd Shifted(const Eigen::VectorXd& w) const {
      Eigen::VectorXd out(w.size());
      for (int i = 0; i < w.size(); ++i) out[i] = w[column_source_[i]];
      return out;
    }

    RowSet rows_;
    SparseNlpStructure s_;
    std::vector<Parameter> parameters_;  // p_0 .. p_N, set by SetParameter
    // Where each variable and row of the shifted start comes from: the same
    // quantity one stage later, or itself at the last stage.
    std::vector<int> column_source_, row_source_;
    int evaluations_ = 0;
    double evaluation_time_ = 0.0;
  };

  static std::unique_ptr<Nlp> MakeNlp(const Problem& problem, const OcpConstraints<Problem>& c,
                                      const OcpIpoptOptions& o) {
    if (o.transcription == OcpIpoptOptions::Transcription::kCondensed) {
      return std::make_unique<Condensed>(problem, c, o);
    }
    return std::make_unique<MultipleShooting>(problem, c, o);
  }

  // Multiple shooting: x_k and u_k are variables, the defects equalities.
  class MultipleShooting : public Nlp {
    using Nlp::column_source_, Nlp::row_source_, Nlp::parameters_, Nlp::rows_, Nlp::s_;

   public:
    using Jet2 = SecondOrderJet<kNw>;
    const Problem& problem() const override { return eval_.problem(); }

    MultipleShooting(const Problem& problem, const OcpConstraints<Problem>& c,
                     const OcpIpoptOptions& o)
        : eval_(problem), N_(o.horizon), exact_(o.hessian == OcpIpoptOptions::Hessian::kExact) {
      parameters_.assign(N_ + 1, Parameter::Zero());
      stage_.resize(N_);
      n_primal_ = N_ * kNw + kNx;
      int row = kNx;  // after x_0 = x0
      int column = n_primal_;
      defect_row_.resize(N_);
      rows_.Build(c, N_, false, &row, &column, [&](int k) {
        defect_row_[k] = row;
        row += kNx;
      });
      m_ = row;
      n_ = column;
      BuildStructure(c);
    }

    int StateColumn(int k) const override { return k * kNw; }
    int InputColumn(int k) const override { return k * kNw + kNx; }

    void SetParameter(int stage, const Parameter& p) override {
      parameters_[stage] = p;
      cache_.valid = false;
    }
    void SetMeasurement(const State& x0, Eigen::VectorXd* w) override {
      s_.g_lower.template head<kNx>() = x0;
      s_.g_upper.template head<kNx>() = x0;
      w->segment<kNx>(StateColumn(0)) = x0;
    }
    void ColdStart(const State& x0, Eigen::VectorXd* w) override {
      w->setZero();
      State x = x0, next;
      bool ok = true;
      for (int k = 0; k <= N_; ++k) {
        w->segment<kNx>(StateColumn(k)) = ok ? x : x0;
        if (k == N_) break;
        ok = ok && eval_.Dynamics(x, Input::Zero(), parameters_[k].data(), &next);
        if (ok) x = next;
      }
    }
    void Pack(const std::vector<State>& x, const std::vector<Input>& u,
              Eigen::VectorXd* w) override {
      for (int k = 0; k <= N_; ++k) w->segment<kNx>(StateColumn(k)) = x[k];
      for (int k = 0; k < N_; ++k) w->segment<kNu>(InputColumn(k)) = u[k];
    }
    void Unpack(const Eigen::VectorXd& w, std::vector<State>* x,
                std::vector<Input>* u) override {
      for (int k = 0; k <= N_ && x; ++k) (*x)[k] = w.segment<kNx>(StateColumn(k));
      for (int k = 0; k < N_ && u; ++k) (*u)[k] = w.segment<kNu>(InputColumn(k));
    }

    bool EvalF(const double* x, bool, double* f) override {
      if (!Prepare(x, false)) return false;
      *f = Cost(stage_, rN_, rows_, x);
      return true;
    }

    bool EvalGradF(const double* x, bool, double* grad) override {
      if (!Prepare(x, true)) return false;
      Eigen::Map<Eigen::VectorXd> g(grad, s_.n());
      g.setZero();
      for (int k = 0; k < N_; ++k) {
        const StageData& d = stage_[k];
        g.segment<kNx>(StateColumn(k)).noalias() = d.Jx.transpose() * d.r;
        g.segment<kNu>(InputColumn(k)).noalias() = d.Ju.transpose() * d.r;
      }
      if constexpr (kNrN > 0) g.segment<kNx>(StateColumn(N_)).noalias() = JrN_.transpose() * rN_;
      rows_.SlackGradient(x, grad);
      return true;
    }

    bool EvalG(const double* x, bool, double* g) override {
      if (!Prepare(x, false)) return false;
      for (int i = 0; i < kNx; ++i) g[i] = x[StateColumn(0) + i];
      for (int k = 0; k < N_; ++k) {
        for (int i = 0; i < kNx; ++i) {
          g[defect_row_[k] + i] = stage_[k].x_next[i] - x[StateColumn(k + 1) + i];
        }
      }
      rows_.PutValues([&](const Row& r) { return RawValue(r, x); }, x, g);
      return true;
    }

    // Entries in the order BuildStructure pushed them.
    bool EvalJacobian(const double* x, bool, double* values) override {
      if (!Prepare(x, true)) return false;
      double* out = values;
      for (int i = 0; i < kNx; ++i) *out++ = 1.0;
      for (int k = 0; k < N_; ++k) {
        const StageData& d = stage_[k];
        for (int i = 0; i < kNx; ++i) {
          for (int j = 0; j < kNx; ++j) *out++ = d.A(i, j);
          for (int j = 0; j < kNu; ++j) *out++ = d.B(i, j);
          *out++ = -1.0;
        }
      }
      for (const Row& r : rows_.rows) {
        switch (r.kind) {
          case Kind::kPath:
            if constexpr (kNh > 0) {
              const StageData& d = stage_[r.stage];
              for (int j = 0; j < kNx; ++j) *out++ = d.Hx(r.index, j);
              for (int j = 0; j < kNu; ++j) *out++ = d.Hu(r.index, j);
            }
            break;
          case Kind::kInput:
          case Kind::kState:
            *out++ = 1.0;
            break;
          case Kind::kTerminal:
            if constexpr (kNhN > 0) {
              for (int j = 0; j < kNx; ++j) *out++ = HhN_(r.index, j);
            }
            break;
        }
        RowSet::PutSlackJacobian(r, &out);
      }
      return true;
    }

    bool EvalHessian(const double* x, bool, double obj_factor, const double* lambda,
                     double* values) override {
      const auto t0 = std::chrono::steady_clock::now();
      const bool ok = exact_ ? ExactHessian(x, obj_factor, lambda, values)
                             : GaussNewtonHessian(x, obj_factor, values);
      this->evaluation_time_ +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      return ok;
    }

    Eigen::VectorXd ShiftPrimal(const Eigen::VectorXd& w) override {
      Eigen::VectorXd out = this->Shifted(w);
      const State xN = w.segment<kNx>(StateColumn(N_));
      const Input uN = w.segment<kNu>(InputColumn(N_ - 1));
      State next;
      if (eval_.Dynamics(xN, uN, parameters_[N_].data(), &next)) {
        out.segment<kNx>(StateColumn(N_)) = next;
      }
      return out;
    }
    void ShiftMultipliers(Multipliers* m) const override {
      if (m->lambda.size() != s_.m() || m->z_lower.size() != s_.n()) return;
      const Eigen::VectorXd first_defect = m->lambda.segment<kNx>(defect_row_[0]);
      Nlp::ShiftMultipliers(m);
      // x_0 = x0 takes over the role of the first defect's -x_1 term.
      m->lambda.head<kNx>() = -first_defect;
    }

    void UnpackMultipliers(const Multipliers& m, const Eigen::VectorXd&,
                           StageMultipliers* out) override {
      // The NLP's row is x_0 - x0 = 0; SqpSolver's pi_0 multiplies x0 - x_0.
      out->dynamics[0] = -m.lambda.head<kNx>();
      for (int k = 0; k < N_; ++k) {
        out->dynamics[k + 1] = m.lambda.segment<kNx>(defect_row_[k]);
        out->input[k] = m.z_upper.segment<kNu>(InputColumn(k)) -
                        m.z_lower.segment<kNu>(InputColumn(k));
        out->path[k].setZero();
      }
      for (int k = 1; k <= N_; ++k) {
        out->state[k] = m.z_upper.segment<kNx>(StateColumn(k)) -
                        m.z_lower.segment<kNx>(StateColumn(k));
      }
      out->terminal.setZero();
      rows_.PutMultipliers(m.lambda, out);
    }

   private:

    void BuildStructure(const OcpConstraints<Problem>& c) {
      const double inf = std::numeric_limits<double>::infinity();
      s_.x_lower = Eigen::VectorXd::Constant(n_, -inf);
      s_.x_upper = Eigen::VectorXd::Constant(n_, inf);
      for (int k = 0; k <= N_; ++k) {
        for (int i = 0; i < kNu && k < N_; ++i) {
          const InequalityBound& b = c.input()[i];
          if (b.active() && !b.soft) {
            s_.x_lower[InputColumn(k) + i] = b.enforced_lo();
            s_.x_upper[InputColumn(k) + i] = b.enforced_hi();
          }
        }
        for (int i = 0; i < kNx && k >= 1; ++i) {
          const InequalityBound& b = c.state()[i];
          if (b.active() && !b.soft) {
            s_.x_lower[StateColumn(k) + i] = b.enforced_lo();
            s_.x_upper[StateColumn(k) + i] = b.enforced_hi();
          }
        }
      }
      s_.g_lower = Eigen::VectorXd::Zero(m_);  // x_0 = x0 (set per solve), defects = 0
      s_.g_upper = Eigen::VectorXd::Zero(m_);
      rows_.SetBounds(&s_);
      auto jac = [this](int row, int col) {
        s_.jacobian_rows.push_back(row);
        s_.jacobian_cols.push_back(col);
      };
      for (int i = 0; i < kNx; ++i) jac(i, StateColumn(0) + i);
      for (int k = 0; k < N_; ++k) {
        for (int i = 0; i < kNx; ++i) {
          for (int j = 0; j < kNw; ++j) jac(defect_row_[k] + i, StateColumn(k) + j);
          jac(defect_row_[k] + i, StateColumn(k + 1) + i);
        }
      }
      for (const Row& r : rows_.rows) {
        switch (r.kind) {
          case Kind::kPath:
            for (int j = 0; j < kNw; ++j) jac(r.row, StateColumn(r.stage) + j);
            break;
          case Kind::kInput:
            jac(r.row, InputColumn(r.stage) + r.index);
            break;
          case Kind::kState:
            jac(r.row, StateColumn(r.stage) + r.index);
            break;
          case Kind::kTerminal:
            for (int j = 0; j < kNx; ++j) jac(r.row, StateColumn(N_) + j);
            break;
        }
        rows_.PushSlackJacobian(r, &s_);
      }
      auto hess = [this](int row, int col) {
        s_.hessian_rows.push_back(row);
        s_.hessian_cols.push_back(col);
      };
      for (int k = 0; k < N_; ++k) {
        for (int i = 0; i < kNw; ++i) {
          for (int j = 0; j <= i; ++j) hess(StateColumn(k) + i, StateColumn(k) + j);
        }
      }
      for (int i = 0; i < kNx; ++i) {
        for (int j = 0; j <= i; ++j) hess(StateColumn(N_) + i, StateColumn(N_) + j);
      }
      rows_.PushSlackHessian(&s_);
      BuildShift();
    }

    // Where each variable and row of the shifted start comes from: the same
    // quantity one stage later, or itself at the last stage.
    void BuildShift() {
      column_source_.resize(n_);
      row_source_.resize(m_);
      for (int i = 0; i < n_; ++i) column_source_[i] = i;
      for (int j = 0; j < m_; ++j) row_source_[j] = j;
      for (int k = 0; k < N_; ++k) {
        for (int i = 0; i < kNx; ++i) column_source_[StateColumn(k) + i] = StateColumn(k + 1) + i;
      }
      for (int k = 0; k + 1 < N_; ++k) {
        for (int i = 0; i < kNu; ++i) column_source_[InputColumn(k) + i] = InputColumn(k + 1) + i;
        for (int i = 0; i < kNx; ++i) row_source_[defect_row_[k] + i] = defect_row_[k + 1] + i;
      }
      rows_.ShiftSources(&column_source_, &row_source_);
    }

    // The row's value before slacks: u_k[i], x_k[i], h_k[i] or h_N[i].
    double RawValue(const Row& r, const double* x) const override {
      switch (r.kind) {
        case Kind::kPath:
          return stage_[r.stage].h[r.index];
        case Kind::kInput:
          return x[InputColumn(r.stage) + r.index];
        case Kind::kState:
          return x[StateColumn(r.stage) + r.index];
        case Kind::kTerminal:
          return hN_[r.index];
      }
      return 0.0;
    }

    // Values (and, with derivatives, first derivatives) of every stage at
    // x, cached until x or a parameter changes.
    bool Prepare(const double* x, bool derivatives) override {
      return cache_.Prepare(x, n_, n_primal_, derivatives, &this->evaluations_,
                            &this->evaluation_time_, [&] { return Evaluate(x, derivatives); });
    }
    bool Evaluate(const double* x, bool derivatives) {
      bool ok = true;
      for (int k = 0; k < N_ && ok; ++k) {
        StageData& d = stage_[k];
        const State xk = Eigen::Map<const State>(x + StateColumn(k));
        const Input uk = Eigen::Map<const Input>(x + InputColumn(k));
        const double* p = parameters_[k].data();
        ok = derivatives ? eval_.Evaluate(xk, uk, p, &d.x_next, &d.r, &d.h, &d.A, &d.B, &d.Jx,
                                          &d.Ju, &d.Hx, &d.Hu)
                         : eval_.Evaluate(xk, uk, p, &d.x_next, &d.r, &d.h);
      }
      if (ok) {
        const State xN = Eigen::Map<const State>(x + StateColumn(N_));
        ok = derivatives ? eval_.EvaluateTerminal(xN, parameters_[N_].data(), &rN_, &hN_, &JrN_,
                                                  &HhN_)
                         : eval_.EvaluateTerminal(xN, parameters_[N_].data(), &rN_, &hN_);
      }
      return ok;
    }
    bool GaussNewtonHessian(const double* x, double sigma, double* values) {
      if (!Prepare(x, true)) return false;
      double* out = values;
      static_assert((!Evaluator::ResidualX::IsRowMajor || kNr == 1) &&
                        (!Evaluator::ResidualU::IsRowMajor || kNr == 1) &&
                        (!Evaluator::TerminalResidualX::IsRowMajor || Evaluator::kNrNs == 1),
                    "PutGaussNewton reads the Jacobians column by column");
      for (int k = 0; k < N_; ++k) {
        internal::PutGaussNewton<kNr, kNx, kNw>(sigma, stage_[k].Jx.data(), stage_[k].Ju.data(),
                                                &out);
      }
      if constexpr (kNrN > 0) {
        internal::PutGaussNewton<kNrN, kNx, kNx>(sigma, JrN_.data(), nullptr, &out);
      } else {
        for (int i = 0; i < kNx * (kNx + 1) / 2; ++i) *out++ = 0.0;
      }
      rows_.PutSlackHessian(sigma, &out);
      return true;
    }

    // Per stage, one pass of each functor on SecondOrderJets seeded with
    // (x_k, u_k); the Hessian of
    //   sigma/2 |r|^2 + pi_k' f + sum_i mu_i h_i
    // is then sigma sum_i (r_i Hess r_i + grad r_i grad r_i') + ...
    bool ExactHessian(const double* x, double sigma, const double* lambda, double* values) {
      double* out = values;
      typename Jet2::PackedHessian H;
      auto row_it = rows_.rows.begin();
      ++this->evaluations_;
      for (int k = 0; k < N_; ++k) {
        for (int i = 0; i < kNx; ++i) wx_[i] = Jet2(x[StateColumn(k) + i], i);
        for (int i = 0; i < kNu; ++i) wu_[i] = Jet2(x[InputColumn(k) + i], kNx + i);
        const double* p = parameters_[k].data();
        const Problem& problem = eval_.problem();
        H.setZero();
        if (!problem.Residual(wx_.data(), wu_.data(), p, r2_.data())) return false;
        for (int i = 0; i < kNr; ++i) internal::AddCurvature(sigma * r2_[i].a, sigma, r2_[i], &H);
        if (!problem.Dynamics(wx_.data(), wu_.data(), p, f2_.data())) return false;
        for (int i = 0; i < kNx; ++i) internal::AddCurvature(lambda[defect_row_[k] + i], f2_[i], &H);
        if constexpr (kNh > 0) {
          bool evaluated = false;
          for (; row_it != rows_.rows.end() && row_it->stage == k; ++row_it) {
            if (row_it->kind != Kind::kPath) continue;
            if (!evaluated) {
              if (!problem.PathConstraint(wx_.data(), wu_.data(), p, h2_.data())) return false;
              evaluated = true;
            }
            internal::AddCurvature(lambda[row_it->row], h2_[row_it->index], &H);
          }
        }
        if (!internal::PutLowerTriangle<kNw>(H, &out)) return false;
      }
      // The terminal functors on the stages' jets (u's part unseeded: one
      // instantiation of the user's code serves both), H's leading block.
      H.setZero();
      for (int i = 0; i < kNx; ++i) wx_[i] = Jet2(x[StateColumn(N_) + i], i);
      const double* pN = parameters_[N_].data();
      if constexpr (kNrN > 0) {
        if (!eval_.problem().TerminalResidual(wx_.data(), pN, rN2_.data())) return false;
        for (int i = 0; i < kNrN; ++i) internal::AddCurvature(sigma * rN2_[i].a, sigma, rN2_[i], &H);
      }
      if constexpr (kNhN > 0) {
        bool evaluated = false;
        for (const Row& r : rows_.rows) {
          if (r.kind != Kind::kTerminal) continue;
          if (!evaluated) {
            if (!eval_.problem().TerminalConstraint(wx_.data(), pN, hN2_.data())) return false;
            evaluated = true;
          }
          internal::AddCurvature(lambda[r.row], hN2_[r.index], &H);
        }
      }
      if (!internal::PutLowerTriangle<kNx>(H, &out)) return false;
      rows_.PutSlackHessian(sigma, &out);
      return true;
    }


    Evaluator eval_;
    int N_;
    bool exact_;
    int n_primal_ = 0, n_ = 0, m_ = 0;
    std::vector<int> defect_row_;

    PointCache cache_;  // Prepare's
    std::vector<StageData> stage_;
    typename Evaluator::TerminalResidual rN_;
    Terminal hN_;
    typename Evaluator::TerminalResidualX JrN_;
    typename Evaluator::TerminalX HhN_;

    // Second-order buffers of ExactHessian.
    Eigen::Matrix<Jet2, kNx, 1> wx_, f2_;
    Eigen::Matrix<Jet2, kNu, 1> wu_;
    Eigen::Matrix<Jet2, kNr, 1> r2_;
    Eigen::Matrix<Jet2, Evaluator::kNhs, 1> h2_;
    Eigen::Matrix<Jet2, Evaluator::kNrNs, 1> rN2_;
    Eigen::Matrix<Jet2, Evaluator::kNhNs, 1> hN2_;
  };

  // The condensed (single-shooting) transcription: the inputs and the
  // slacks are the variables, the states x_k(u) are simulated from the
  // measurement, with their sensitivities S_k = dx_k / du,
  //   S_0 = 0, S_{k+1} = A_k S_k + B_k E_k   (E_k picks u_k),
  // so that a stage's residual has the Jacobian Jx_k S_k + Ju_k E_k. Hard
  // input bounds are variable bounds; every other bound (hard state
  // bounds too) is a row, dense in the inputs before it. Gauss-Newton
  // Hessian sum G_k' G_k (dense, N kNu square).
  class Condensed : public Nlp {
    using Nlp::column_source_, Nlp::row_source_, Nlp::parameters_, Nlp::rows_, Nlp::s_;

   public:
    const Problem& problem() const override { return eval_.problem(); }
    Condensed(const Problem& problem, const OcpConstraints<Problem>& c, const OcpIpoptOptions& o)
        : eval_(problem),
          N_(o.horizon),
          nu_all_(o.horizon * kNu),
          dynamics_multipliers_(o.dynamics_multipliers) {
      parameters_.assign(N_ + 1, Parameter::Zero());
      stage_.resize(N_);
      xs_.assign(N_ + 1, State::Zero());
      S_.assign((N_ + 1) * N_, InputMatrix::Zero());
      G_.setZero(N_ * kNr + kNrN, nu_all_);
      r_.setZero(N_ * kNr + kNrN);
      int row = 0;
      int column = nu_all_;
      rows_.Build(c, N_, true, &row, &column, [](int) {});
      m_ = row;
      n_ = column;
      BuildStructure(c);
    }

    int StateColumn(int) const override { return -1; }
    int InputColumn(int k) const override { return k * kNu; }

    void SetParameter(int stage, const Parameter& p) override {
      parameters_[stage] = p;
      cache_.valid = false;
    }
    void SetMeasurement(const State& x0, Eigen::VectorXd*) override {
      x0_ = x0;
      cache_.valid = false;
    }
    void ColdStart(const State& x0, Eigen::VectorXd* w) override {
      w->setZero();
      SetMeasurement(x0, w);
    }
    void Pack(const std::vector<State>& x, const std::vector<Input>& u,
              Eigen::VectorXd* w) override {
      SetMeasurement(x[0], w);
      for (int k = 0; k < N_; ++k) w->segment<kNu>(InputColumn(k)) = u[k];
    }
    // The inputs, and the states simulated from the measurement (the last
    // one repeated from where the simulation fails): the cached pass's if
    // it is at w (after a solve), else a new pass, cached (the Summary's
    // residuals at w then reuse it).
    void Unpack(const Eigen::VectorXd& w, std::vector<State>* x,
                std::vector<Input>* u) override {
      for (int k = 0; k < N_ && u; ++k) (*u)[k] = w.segment<kNu>(InputColumn(k));
      if (x == nullptr) return;
      if (Prepare(w.data(), false)) {
        *x = xs_;
        return;
      }
      (*x)[0] = x0_;
      bool ok = true;
      for (int k = 0; k < N_; ++k) {
        State next;
        ok = ok && eval_.Dynamics((*x)[k], Input(w.segment<kNu>(InputColumn(k))),
                                  parameters_[k].data(), &next);
        (*x)[k + 1] = ok ? next : (*x)[k];
      }
    }

    bool EvalF(const double* x, bool, double* f) override {
      if (!Prepare(x, false)) return false;
      *f = Cost(stage_, rN_, rows_, x);
      return true;
    }

    bool EvalGradF(const double* x, bool, double* grad) override {
      if (!Prepare(x, true)) return false;
      Eigen::Map<Eigen::VectorXd> g(grad, s_.n());
      g.setZero();
      for (int i = 0; i < nu_all_; ++i) {
        const int r0 = FirstRow(i), n = static_cast<int>(r_.size()) - r0;
        g[i] = G_.col(i).segment(r0, n).dot(r_.segment(r0, n));
      }
      rows_.SlackGradient(x, grad);
      return true;
    }

    bool EvalG(const double* x, bool, double* g) override {
      if (!Prepare(x, false)) return false;
      rows_.PutValues([&](const Row& r) { return RawValue(r, x); }, x, g);
      return true;
    }

    // Entries in the order BuildStructure pushed them: a row at stage k
    // depends on u_0 .. u_{k-1} through x_k (and a path row on u_k).
    bool EvalJacobian(const double* x, bool, double* values) override {
      if (!Prepare(x, true)) return false;
      double* out = values;
      for (const Row& r : rows_.rows) {
        const int k = r.stage, c = k * kNu;
        switch (r.kind) {
          case Kind::kPath:
            if constexpr (kNh > 0) {
              const StageData& d = stage_[k];
              for (int j = 0; j < c; ++j) *out++ = d.Hx.row(r.index).dot(Column(k, j));
              for (int j = 0; j < kNu; ++j) *out++ = d.Hu(r.index, j);
            }
            break;
          case Kind::kInput:
            *out++ = 1.0;
            break;
          case Kind::kState:
            for (int j = 0; j < c; ++j) *out++ = Column(k, j)[r.index];
            break;
          case Kind::kTerminal:
            if constexpr (kNhN > 0) {
              for (int j = 0; j < nu_all_; ++j) *out++ = HhN_.row(r.index).dot(Column(N_, j));
            }
            break;
        }
        RowSet::PutSlackJacobian(r, &out);
      }
      return true;
    }

    // sigma G'G (the Gauss-Newton Hessian; OcpIpoptOptions::IsValid refuses
    // kExact here), entry by entry over G's nonzero rows.
    bool EvalHessian(const double* x, bool, double sigma, const double*,
                     double* values) override {
      if (!Prepare(x, true)) return false;
      const auto t0 = std::chrono::steady_clock::now();
      double* out = values;
      bool finite = true;
      for (int i = 0; i < nu_all_; ++i) {
        // Column i of G is zero above stage i / kNu's rows; j <= i's too.
        const int r0 = FirstRow(i), n = static_cast<int>(r_.size()) - r0;
        for (int j = 0; j <= i; ++j) {
          const double h = sigma * G_.col(i).segment(r0, n).dot(G_.col(j).segment(r0, n));
          finite = finite && std::isfinite(h);
          *out++ = h;
        }
      }
      rows_.PutSlackHessian(sigma, &out);
      this->evaluation_time_ +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      return finite;
    }

    // The inputs and slacks shifted; the simulation then starts from the
    // predicted x_1 (the cached pass's, if it is at w).
    Eigen::VectorXd ShiftPrimal(const Eigen::VectorXd& w) override {
      Eigen::VectorXd out = this->Shifted(w);
      State next;
      if (cache_.HasValuesAt(w.data(), nu_all_)) {  // xs_: the simulation at w
        x0_ = xs_[1];
        cache_.valid = false;
      } else if (eval_.Dynamics(x0_, Input(w.template segment<kNu>(0)), parameters_[0].data(),
                                &next)) {
        x0_ = next;
        cache_.valid = false;
      }
      return out;
    }
    // The rows' and bounds' multipliers as Ipopt has them; the dynamics'
    // from the stationarity in x_k of the multiple-shooting Lagrangian
    // (OcpIpopt's comment), backwards from the terminal stage:
    //   pi_N = Jr_N' r_N + Hh_N' mu_N + mu_x,N,
    //   pi_k = Jx_k' r_k + A_k' pi_{k+1} + Hx_k' mu_h,k + mu_x,k.
    void UnpackMultipliers(const Multipliers& m, const Eigen::VectorXd& w,
                           StageMultipliers* out) override {
      for (int k = 0; k < N_; ++k) {
        out->input[k] = m.z_upper.segment<kNu>(InputColumn(k)) -
                        m.z_lower.segment<kNu>(InputColumn(k));
        out->path[k].setZero();
      }
      for (State& s : out->state) s.setZero();
      out->terminal.setZero();
      rows_.PutMultipliers(m.lambda, out);
      if (!dynamics_multipliers_ || !Prepare(w.data(), true)) {
        for (State& pi : out->dynamics) pi.setZero();
        return;
      }
      State pi = out->state[N_];
      if constexpr (kNrN > 0) pi.noalias() += JrN_.transpose() * rN_;
      if constexpr (kNhN > 0) pi.noalias() += HhN_.transpose() * out->terminal;
      out->dynamics[N_] = pi;
      for (int k = N_ - 1; k >= 0; --k) {
        const StageData& d = stage_[k];
        State next = out->state[k];  // zero at k = 0
        next.noalias() += d.Jx.transpose() * d.r;
        next.noalias() += d.A.transpose() * pi;
        if constexpr (kNh > 0) next.noalias() += d.Hx.transpose() * out->path[k];
        pi = next;
        out->dynamics[k] = pi;
      }
    }

   private:
    // dx_k / du_j (zero for j >= k), and its column for input column c.
    InputMatrix& Sensitivity(int k, int j) { return S_[k * N_ + j]; }
    auto Column(int k, int c) const { return S_[k * N_ + c / kNu].col(c % kNu); }

    // The first row of G that input column i reaches (its stage's first).
    static int FirstRow(int i) { return (i / kNu) * kNr; }

    void BuildStructure(const OcpConstraints<Problem>& c) {
      const double inf = std::numeric_limits<double>::infinity();
      s_.x_lower = Eigen::VectorXd::Constant(n_, -inf);
      s_.x_upper = Eigen::VectorXd::Constant(n_, inf);
      for (int k = 0; k < N_; ++k) {
        for (int i = 0; i < kNu; ++i) {
          const InequalityBound& b = c.input()[i];
          if (b.active() && !b.soft) {
            s_.x_lower[InputColumn(k) + i] = b.enforced_lo();
            s_.x_upper[InputColumn(k) + i] = b.enforced_hi();
          }
        }
      }
      s_.g_lower = Eigen::VectorXd::Zero(m_);
      s_.g_upper = Eigen::VectorXd::Zero(m_);
      rows_.SetBounds(&s_);
      auto jac = [this](int row, int col) {
        s_.jacobian_rows.push_back(row);
        s_.jacobian_cols.push_back(col);
      };
      for (const Row& r : rows_.rows) {
        const int c = r.stage * kNu;
        switch (r.kind) {
          case Kind::kPath:
            for (int j = 0; j < c + kNu; ++j) jac(r.row, j);
            break;
          case Kind::kInput:
            jac(r.row, InputColumn(r.stage) + r.index);
            break;
          case Kind::kState:
            for (int j = 0; j < c; ++j) jac(r.row, j);
            break;
          case Kind::kTerminal:
            for (int j = 0; j < nu_all_; ++j) jac(r.row, j);
            break;
        }
        rows_.PushSlackJacobian(r, &s_);
      }
      for (int i = 0; i < nu_all_; ++i) {
        for (int j = 0; j <= i; ++j) {
          s_.hessian_rows.push_back(i);
          s_.hessian_cols.push_back(j);
        }
      }
      rows_.PushSlackHessian(&s_);
      column_source_.resize(n_);
      row_source_.resize(m_);
      for (int i = 0; i < n_; ++i) column_source_[i] = i;
      for (int j = 0; j < m_; ++j) row_source_[j] = j;
      for (int k = 0; k + 1 < N_; ++k) {
        for (int i = 0; i < kNu; ++i) column_source_[InputColumn(k) + i] = InputColumn(k + 1) + i;
      }
      rows_.ShiftSources(&column_source_, &row_source_);
    }

    // The row's value before slacks: h_k[i], u_k[i], x_k[i] or h_N[i].
    double RawValue(const Row& r, const double* x) const override {
      switch (r.kind) {
        case Kind::kPath:
          return stage_[r.stage].h[r.index];
        case Kind::kInput:
          return x[InputColumn(r.stage) + r.index];
        case Kind::kState:
          return xs_[r.stage][r.index];
        case Kind::kTerminal:
          return hN_[r.index];
      }
      return 0.0;
    }

    // The simulation from x0_ at the inputs x (with the sensitivities when
    // `derivatives`), cached until x, the measurement or a parameter
    // changes.
    bool Prepare(const double* x, bool derivatives) override {
      return cache_.Prepare(x, n_, nu_all_, derivatives, &this->evaluations_,
                            &this->evaluation_time_, [&] { return Evaluate(x, derivatives); });
    }
    bool Evaluate(const double* x, bool derivatives) {
      bool ok = true;
      xs_[0] = x0_;
      for (int k = 0; k < N_ && ok; ++k) {
        StageData& d = stage_[k];
        const Input uk = Eigen::Map<const Input>(x + InputColumn(k));
        const double* p = parameters_[k].data();
        ok = derivatives ? eval_.Evaluate(xs_[k], uk, p, &d.x_next, &d.r, &d.h, &d.A, &d.B,
                                          &d.Jx, &d.Ju, &d.Hx, &d.Hu)
                         : eval_.Evaluate(xs_[k], uk, p, &d.x_next, &d.r, &d.h);
        if (!ok) break;
        xs_[k + 1] = d.x_next;
        if (derivatives) {
          // S_{k+1}, and stage k's rows of G (zero from column (k + 1) kNu
          // on), block by fixed-size block (Eigen's products on dynamic
          // column blocks here cost 1.3x the evaluation itself).
          for (int j = 0; j < k; ++j) {
            Sensitivity(k + 1, j).noalias() = d.A * Sensitivity(k, j);
            G_.template block<kNr, kNu>(k * kNr, j * kNu).noalias() = d.Jx * Sensitivity(k, j);
          }
          Sensitivity(k + 1, k) = d.B;
          G_.template block<kNr, kNu>(k * kNr, k * kNu) = d.Ju;
          r_.template segment<kNr>(k * kNr) = d.r;
        }
      }
      if (ok) {
        ok = derivatives
                 ? eval_.EvaluateTerminal(xs_[N_], parameters_[N_].data(), &rN_, &hN_, &JrN_, &HhN_)
                 : eval_.EvaluateTerminal(xs_[N_], parameters_[N_].data(), &rN_, &hN_);
        if constexpr (kNrN > 0) {
          if (ok && derivatives) {
            for (int j = 0; j < N_; ++j) {
              G_.template block<kNrN, kNu>(N_ * kNr, j * kNu).noalias() =
                  JrN_.template topRows<kNrN>() * Sensitivity(N_, j);
            }
            r_.tail(kNrN) = rN_.template head<kNrN>();
          }
        }
      }
      return ok;
    }

    Evaluator eval_;
    int N_, nu_all_;
    bool dynamics_multipliers_;  // OcpIpoptOptions'
    int n_ = 0, m_ = 0;
    State x0_ = State::Zero();

    PointCache cache_;  // Prepare's
    std::vector<StageData> stage_;
    std::vector<State> xs_;               // x_0 .. x_N
    std::vector<InputMatrix> S_;          // dx_k / du_j at k N + j
    typename Evaluator::TerminalResidual rN_;
    Terminal hN_;
    typename Evaluator::TerminalResidualX JrN_;
    typename Evaluator::TerminalX HhN_;
    // The residuals r = (r_0 .. r_{N-1}, r_N) and their Jacobian in u,
    // G = dr/du: stage k's rows [Jx_k S_k  Ju_k  0], the terminal's Jr_N S_N.
    Eigen::MatrixXd G_;
    Eigen::VectorXd r_;
  };

  void UnpackPrimal() {
    nlp_->Unpack(w_, &states_, &inputs_);
    states_stale_ = false;
  }

  OcpIpoptOptions options_;
  std::unique_ptr<Nlp> nlp_;
  SparseIpoptSolver solver_;
  Eigen::VectorXd w_;  // the NLP's variables: the start of the next solve
  bool have_guess_ = false;
  // states_ is filled by state() when stale (after ShiftWarmStart).
  mutable std::vector<State> states_;
  mutable bool states_stale_ = false;
  std::vector<Input> inputs_;
  StageMultipliers multipliers_;
  InputBox<kNu> input_box_;
  Input command_;
};

}  // namespace nmpc

#endif  // NMPC_IPOPT_OCP_IPOPT_H_
