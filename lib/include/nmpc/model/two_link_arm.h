// The two-link arm in a vertical plane of the paper scenario (SCENARIO.md,
// paper eq. 39 and Table I). q1 from the horizontal, q2 relative to link 1,
// gravity along -y:
//
//   M11 = m1 lc1^2 + I1 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos q2) + I2
//   M12 = M21 = m2 (lc2^2 + l1 lc2 cos q2) + I2
//   M22 = m2 lc2^2 + I2
//   C   = (-m2 l1 lc2 sin q2 (2 dq1 dq2 + dq2^2),  m2 l1 lc2 sin q2 dq1^2)
//   G   = ((m1 lc1 + m2 l1) g cos q1 + m2 lc2 g cos(q1 + q2),  m2 lc2 g cos(q1 + q2))
//   F   = (b1 dq1, b2 dq2)
//
//   nmpc::TwoLinkArm plant;                                  // Table I
//   nmpc::TwoLinkArm nominal(nmpc::TwoLinkArmParameters().Scaled(0.2));
#ifndef NMPC_MODEL_TWO_LINK_ARM_H_
#define NMPC_MODEL_TWO_LINK_ARM_H_

#include <cmath>
#include <string>

#include <Eigen/Core>

#include "nmpc/model/manipulator.h"

namespace nmpc {

struct TwoLinkArmParameters {
  double m1 = 2.75, m2 = 2.75;    // kg, link masses
  double l1 = 0.4, l2 = 0.4;      // m, link lengths (l2 enters no dynamics term)
  double lc1 = 0.2, lc2 = 0.2;    // m, joint to centre of mass
  double I1 = 0.15, I2 = 0.15;    // kg m^2, about each link's centre of mass
  double b1 = 1.0, b2 = 1.0;      // N m s / rad, viscous joint friction
  double g = 9.81;                // m / s^2, never scaled by the mismatch

  // The nominal model of SCENARIO.md: each of the ten parameters above (not g)
  // times (1 + delta). Throws std::invalid_argument when 1 + delta <= 0 or
  // delta is not finite.
  TwoLinkArmParameters Scaled(double delta) const;

  // False, naming the field, for a non-finite value, a non-positive mass,
  // length, centre-of-mass distance or inertia, or a negative friction.
  bool IsValid(std::string* why) const;
};

class TwoLinkArm {
 public:
  static constexpr int kNq = 2, kNx = 4, kNu = 2;
  template <typename T>
  using Vec2 = Eigen::Matrix<T, 2, 1>;

  // Throws std::invalid_argument with IsValid's reason.
  explicit TwoLinkArm(const TwoLinkArmParameters& p = {});

  const TwoLinkArmParameters& parameters() const { return p_; }

  template <typename T>
  Eigen::Matrix<T, 2, 2> MassMatrix(const Vec2<T>& q) const {
    using std::cos;
    const T c2 = cos(q(1));
    const double a = p_.m2 * p_.l1 * p_.lc2;
    Eigen::Matrix<T, 2, 2> M;
    M(0, 0) = (p_.m1 * p_.lc1 * p_.lc1 + p_.I1 + p_.m2 * (p_.l1 * p_.l1 + p_.lc2 * p_.lc2) +
               p_.I2) + (2.0 * a) * c2;
    M(0, 1) = (p_.m2 * p_.lc2 * p_.lc2 + p_.I2) + a * c2;
    M(1, 0) = M(0, 1);
    M(1, 1) = T(p_.m2 * p_.lc2 * p_.lc2 + p_.I2);
    return M;
  }

  template <typename T>
  Vec2<T> Coriolis(const Vec2<T>& q, const Vec2<T>& dq) const {
    using std::sin;
    const T s = (p_.m2 * p_.l1 * p_.lc2) * sin(q(1));
    return Vec2<T>(-s * (2.0 * dq(0) * dq(1) + dq(1) * dq(1)),
                   s * dq(0) * dq(0));
  }

  template <typename T>
  Vec2<T> Gravity(const Vec2<T>& q) const {
    using std::cos;
    const T g12 = (p_.m2 * p_.lc2 * p_.g) * cos(q(0) + q(1));
    return Vec2<T>(((p_.m1 * p_.lc1 + p_.m2 * p_.l1) * p_.g) * cos(q(0)) + g12,
                   g12);
  }

  template <typename T>
  Vec2<T> Friction(const Vec2<T>& dq) const {
    return Vec2<T>(p_.b1 * dq(0), p_.b2 * dq(1));
  }

  template <typename T>
  bool operator()(const T* x, const T* u, T* xdot) const {
    return ManipulatorDynamics(*this, x, u, xdot);
  }

 private:
  TwoLinkArmParameters p_;
};

}  // namespace nmpc

#endif  // NMPC_MODEL_TWO_LINK_ARM_H_
