// A damped pendulum, the second model: one joint, angle q from the horizontal,
// point mass m at distance l plus an inertia I about its centre, gravity -y:
//
//   (m l^2 + I) ddq + m g l cos q + b dq = tau
//
// It uses only the public model API (manipulator.h), to keep the concept
// honest: nothing in the toolkit is specific to the two-link arm.
#ifndef NMPC_MODEL_PENDULUM_H_
#define NMPC_MODEL_PENDULUM_H_

#include <cmath>
#include <string>

#include <Eigen/Core>

#include "nmpc/model/manipulator.h"

namespace nmpc {

struct PendulumParameters {
  double mass = 1.0;     // kg
  double length = 0.5;   // m
  double inertia = 0.01; // kg m^2 about the centre of mass
  double damping = 0.1;  // N m s / rad
  double g = 9.81;       // m / s^2

  bool IsValid(std::string* why) const;
};

class Pendulum {
 public:
  static constexpr int kNq = 1, kNx = 2, kNu = 1;
  template <typename T>
  using Vec1 = Eigen::Matrix<T, 1, 1>;

  // Throws std::invalid_argument with IsValid's reason.
  explicit Pendulum(const PendulumParameters& p = {});

  const PendulumParameters& parameters() const { return p_; }

  template <typename T>
  Eigen::Matrix<T, 1, 1> MassMatrix(const Vec1<T>& /*q*/) const {
    return Eigen::Matrix<T, 1, 1>(T(p_.mass * p_.length * p_.length + p_.inertia));
  }
  template <typename T>
  Vec1<T> Coriolis(const Vec1<T>& /*q*/, const Vec1<T>& /*dq*/) const {
    return Vec1<T>(T(0.0));
  }
  template <typename T>
  Vec1<T> Gravity(const Vec1<T>& q) const {
    using std::cos;
    return Vec1<T>(T(p_.mass * p_.g * p_.length) * cos(q(0)));
  }
  template <typename T>
  Vec1<T> Friction(const Vec1<T>& dq) const {
    return Vec1<T>(T(p_.damping) * dq(0));
  }

  template <typename T>
  bool operator()(const T* x, const T* u, T* xdot) const {
    return ManipulatorDynamics(*this, x, u, xdot);
  }

 private:
  PendulumParameters p_;
};

}  // namespace nmpc

#endif  // NMPC_MODEL_PENDULUM_H_
