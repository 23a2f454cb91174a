// Learned corrections of the nominal model (paper section V), as interfaces
// so that any regressor can serve; the GP implementations are in
// gp/gp_corrections.h.
//
// Forward (eq. 35-38): the prediction becomes
//   x_{k+1} = Phi^(x_k, u_k) + (0, eta_FD(x_k, u_k))
// where eta_FD corrects each joint velocity (the positions are left to the
// nominal map), with its Jacobian d eta_FD / d(x, u) for Gauss-Newton.
// Inverse (eqs. 33-34): with eta_ID(x, v) the error between the acceleration
// reached and the acceleration v commanded through the nominal inverse
// dynamics, the command becomes a = v - eta_ID(x, v).
#ifndef NMPC_CONTROL_LEARNED_CORRECTION_H_
#define NMPC_CONTROL_LEARNED_CORRECTION_H_

#include <Eigen/Core>

#include "nmpc/model/manipulator.h"

namespace nmpc {

template <class Model>
class VelocityCorrection {
 public:
  static constexpr int kNq = Model::kNq, kNx = Model::kNx, kNu = Model::kNu;
  using State = Eigen::Matrix<double, kNx, 1>;
  using Joints = JointVector<Model, double>;
  using Jacobian = Eigen::Matrix<double, kNq, kNx + kNu>;  // d eta / d(x, u)

  virtual ~VelocityCorrection() = default;
  // eta_FD(x, u) and, if `jacobian` is not null, its Jacobian. False when it
  // cannot evaluate or a value is not finite. Must not allocate.
  virtual bool Evaluate(const State& x, const Joints& u, Joints* eta,
                        Jacobian* jacobian) const = 0;
};

template <class Model>
class AccelerationCorrection {
 public:
  using State = Eigen::Matrix<double, Model::kNx, 1>;
  using Joints = JointVector<Model, double>;

  virtual ~AccelerationCorrection() = default;
  // eta_ID(x, v). False when it cannot evaluate or is not finite.
  virtual bool Evaluate(const State& x, const Joints& v, Joints* eta) const = 0;
};

}  // namespace nmpc

#endif  // NMPC_CONTROL_LEARNED_CORRECTION_H_
