// Discrete-time maps from continuous dynamics: x_{k+1} = Phi(x_k, u_k).
//
// The input u is held constant over the step dt, which is split into
// `substeps` equal steps h = dt / substeps of
//   explicit Euler:  x <- x + h f(x, u)
//   classical RK4:   k1 = f(x), k2 = f(x + h/2 k1), k3 = f(x + h/2 k2),
//                    k4 = f(x + h k3),  x <- x + h/6 (k1 + 2 k2 + 2 k3 + k4)
// Templated on the scalar, so Jets flow through and give dPhi/dx, dPhi/du.
//
//   nmpc::Discretization d;            // dt = 0.01 s, one RK4 step
//   d.substeps = 10;                   // the paper scenario's true plant
//   nmpc::Discretize(arm, d, x, u, x_next);
#ifndef NMPC_MODEL_INTEGRATOR_H_
#define NMPC_MODEL_INTEGRATOR_H_

#include <string>

#include <Eigen/Core>

namespace nmpc {

enum class IntegrationMethod { kRk4, kEuler };

struct Discretization {
  double dt = 0.01;  // s, the control period of the paper scenario
  int substeps = 1;  // integration steps per dt (the controllers' default: 1)
  IntegrationMethod method = IntegrationMethod::kRk4;

  // False (with a reason) for dt <= 0, non-finite dt or substeps < 1.
  bool IsValid(std::string* why) const;
};

// x_next = Phi(x, u). Returns false when the model cannot evaluate. `x_next`
// may not alias `x`.
template <class Model, typename T>
bool Discretize(const Model& model, const Discretization& d, const T* x,
                const T* u, T* x_next) {
  constexpr int kNx = Model::kNx;
  using Vec = Eigen::Matrix<T, kNx, 1>;
  // Step constants as doubles: a Jet divides through a reciprocal, so T / T
  // would make Jet values differ from double values in the last bit; and a
  // double times a Jet costs half a Jet times a Jet.
  const double h = d.dt / d.substeps, half = 0.5 * h, sixth = h / 6.0;
  Vec s = Eigen::Map<const Vec>(x);
  Vec k1, k2, k3, k4, tmp;
  for (int i = 0; i < d.substeps; ++i) {
    if (!model(s.data(), u, k1.data())) return false;
    if (d.method == IntegrationMethod::kEuler) {
      s += h * k1;
      continue;
    }
    tmp = s + half * k1;
    if (!model(tmp.data(), u, k2.data())) return false;
    tmp = s + half * k2;
    if (!model(tmp.data(), u, k3.data())) return false;
    tmp = s + h * k3;
    if (!model(tmp.data(), u, k4.data())) return false;
    s += sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  Eigen::Map<Vec> out(x_next);
  out = s;
  return true;
}

}  // namespace nmpc

#endif  // NMPC_MODEL_INTEGRATOR_H_
