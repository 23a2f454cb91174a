// Fully actuated manipulators:  M(q) ddq + C(q, dq) + G(q) + F(dq) = tau.
//
// A manipulator model has kNq joints, state x = (q, dq) (kNx = 2 kNq), input
// tau (kNu = kNq), and four templated terms returning fixed-size Eigen types:
//
//   template <typename T> Matrix<T, kNq, kNq> MassMatrix(const Vector<T>& q) const;
//   template <typename T> Vector<T> Coriolis(const Vector<T>& q, const Vector<T>& dq) const;
//   template <typename T> Vector<T> Gravity(const Vector<T>& q) const;
//   template <typename T> Vector<T> Friction(const Vector<T>& dq) const;
//
// From these, this header gives the two feedback-linearization maps of the
// paper (eq. 4) and the model call of model.h:
//   tau = TorqueFromAcceleration(q, dq, v) = M(q) v + C + G + F
//   ddq = AccelerationFromTorque(q, dq, tau) = M(q)^{-1} (tau - C - G - F)
//   ManipulatorDynamics: xdot = (dq, AccelerationFromTorque(q, dq, tau))
// all templated on the scalar. A mass matrix whose leading minors are not
// positive (a singular or indefinite model) makes the acceleration fail.
#ifndef NMPC_MODEL_MANIPULATOR_H_
#define NMPC_MODEL_MANIPULATOR_H_

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "nmpc/common/scalar.h"

namespace nmpc {

template <class Model, typename T>
using JointVector = Eigen::Matrix<T, Model::kNq, 1>;

// tau = M(q) v + C(q, dq) + G(q) + F(dq).
template <class Model, typename T>
JointVector<Model, T> TorqueFromAcceleration(const Model& model,
                                             const JointVector<Model, T>& q,
                                             const JointVector<Model, T>& dq,
                                             const JointVector<Model, T>& v) {
  return model.MassMatrix(q) * v + model.Coriolis(q, dq) + model.Gravity(q) +
         model.Friction(dq);
}

// ddq = M(q)^{-1} (tau - C - G - F). Returns false, leaving ddq untouched,
// when M(q) is not positive definite (checked on the value part).
template <class Model, typename T>
bool AccelerationFromTorque(const Model& model, const JointVector<Model, T>& q,
                            const JointVector<Model, T>& dq,
                            const JointVector<Model, T>& tau,
                            JointVector<Model, T>* ddq) {
  constexpr int kNq = Model::kNq;
  const Eigen::Matrix<T, kNq, kNq> M = model.MassMatrix(q);
  const JointVector<Model, T> rhs =
      tau - model.Coriolis(q, dq) - model.Gravity(q) - model.Friction(dq);
  if constexpr (kNq == 1) {
    if (!(ValuePart(M(0, 0)) > 0.0)) return false;
    (*ddq)(0) = rhs(0) * (1.0 / M(0, 0));
  } else if constexpr (kNq == 2) {
    // Closed form: cheaper than a factorization for Jets, same result.
    const T det = M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0);
    if (!(ValuePart(M(0, 0)) > 0.0) || !(ValuePart(det) > 0.0)) return false;
    // Jets divide through a reciprocal; doing the same for doubles keeps the
    // value parts of both paths bit-identical.
    const T inv_det = 1.0 / det;
    (*ddq)(0) = (M(1, 1) * rhs(0) - M(0, 1) * rhs(1)) * inv_det;
    (*ddq)(1) = (M(0, 0) * rhs(1) - M(1, 0) * rhs(0)) * inv_det;
  } else {
    Eigen::LLT<Eigen::Matrix<T, kNq, kNq>> llt(M);
    if (llt.info() != Eigen::Success) return false;
    *ddq = llt.solve(rhs);
  }
  return true;
}

// The model call of model.h for a manipulator: x = (q, dq), u = tau.
template <class Model, typename T>
bool ManipulatorDynamics(const Model& model, const T* x, const T* u, T* xdot) {
  constexpr int kNq = Model::kNq;
  using Vec = JointVector<Model, T>;
  const Eigen::Map<const Vec> q(x), dq(x + kNq), tau(u);
  Vec ddq;
  if (!AccelerationFromTorque<Model, T>(model, q, dq, tau, &ddq)) return false;
  Eigen::Map<Vec> velocity(xdot), acceleration(xdot + kNq);
  velocity = dq;
  acceleration = ddq;
  return true;
}

}  // namespace nmpc

#endif  // NMPC_MODEL_MANIPULATOR_H_
