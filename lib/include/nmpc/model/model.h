// The model concept: a system described once, templated on the scalar.
//
// A model is a copyable struct with compile-time sizes and one templated call
// that evaluates the continuous dynamics xdot = f(x, u):
//
//   struct Pendulum {
//     static constexpr int kNx = 2, kNu = 1;
//     template <typename T>
//     bool operator()(const T* x, const T* u, T* xdot) const;  // false: cannot evaluate
//   };
//
// `T` is `double` or `ceres::Jet<double, N>`; the toolkit derives everything
// else from this call: discrete maps (integrator.h) and exact Jacobians
// (autodiff_dynamics.h). ModelTraits names the fixed-size Eigen types.
#ifndef NMPC_MODEL_MODEL_H_
#define NMPC_MODEL_MODEL_H_

#include <Eigen/Core>

namespace nmpc {

template <class Model>
struct ModelTraits {
  static constexpr int kNx = Model::kNx;
  static constexpr int kNu = Model::kNu;
  static_assert(kNx > 0 && kNu > 0, "a model needs kNx > 0 and kNu > 0");

  using State = Eigen::Matrix<double, kNx, 1>;
  using Input = Eigen::Matrix<double, kNu, 1>;
  using StateMatrix = Eigen::Matrix<double, kNx, kNx>;  // d(.)/dx
  using InputMatrix = Eigen::Matrix<double, kNx, kNu>;  // d(.)/du
};

}  // namespace nmpc

#endif  // NMPC_MODEL_MODEL_H_
