// Exact Jacobians of a model's dynamics by forward-mode autodiff (ceres::Jet).
//
// For a model f(x, u) (model.h) and its discrete map Phi(x, u) (integrator.h),
// AutoDiffDynamics evaluates, with one pass of Jets of width kNx + kNu,
//   f(x, u),    A = df/dx,    B = df/du        (Continuous)
//   Phi(x, u),  A = dPhi/dx,  B = dPhi/du      (Discrete)
// Seeding x_i with the unit derivative e_i and u_j with e_{kNx + j} makes the
// derivative part of output k row k of [A B]. When no Jacobian is asked for it
// takes a plain-double path.
//
//   nmpc::AutoDiffDynamics<nmpc::TwoLinkArm> dyn(arm, discretization);
//   State x_next; StateMatrix A; InputMatrix B;
//   if (!dyn.Discrete(x, u, &x_next, &A, &B)) { /* model failure */ }
//
// No heap allocation: all buffers are fixed-size members.
#ifndef NMPC_MODEL_AUTODIFF_DYNAMICS_H_
#define NMPC_MODEL_AUTODIFF_DYNAMICS_H_

#include <Eigen/Core>
#include <ceres/jet.h>

#include "nmpc/common/scalar.h"
#include "nmpc/model/integrator.h"
#include "nmpc/model/model.h"
#include "nmpc/model/two_link_arm.h"

namespace nmpc {

template <class Model>
class AutoDiffDynamics {
 public:
  using Traits = ModelTraits<Model>;
  static constexpr int kNx = Traits::kNx;
  static constexpr int kNu = Traits::kNu;
  using State = typename Traits::State;
  using Input = typename Traits::Input;
  using StateMatrix = typename Traits::StateMatrix;
  using InputMatrix = typename Traits::InputMatrix;
  using Jet = ceres::Jet<double, kNx + kNu>;

  explicit AutoDiffDynamics(const Model& model,
                            const Discretization& discretization = {})
      : model_(model), discretization_(discretization) {}

  const Model& model() const { return model_; }
  const Discretization& discretization() const { return discretization_; }

  // xdot = f(x, u) and, if asked, its Jacobians. False when the model cannot
  // evaluate or a value or derivative is not finite.
  bool Continuous(const State& x, const Input& u, State* xdot, StateMatrix* A = nullptr,
                  InputMatrix* B = nullptr);

  // x_next = Phi(x, u) and, if asked, its Jacobians.
  bool Discrete(const State& x, const Input& u, State* x_next, StateMatrix* A = nullptr,
                InputMatrix* B = nullptr);

 private:
  template <class Fn>
  bool Evaluate(Fn&& fn, const State& x, const Input& u, State* out,
                StateMatrix* A, InputMatrix* B) {
    if (A == nullptr && B == nullptr) {
      if (!fn(x.data(), u.data(), out->data())) return false;
      return AllFinite(*out);
    }
    for (int i = 0; i < kNx; ++i) x_jet_[i] = Jet(x[i], i);
    for (int j = 0; j < kNu; ++j) u_jet_[j] = Jet(u[j], kNx + j);
    if (!fn(x_jet_.data(), u_jet_.data(), out_jet_.data())) return false;
    if (!AllFinite(out_jet_)) return false;
    for (int i = 0; i < kNx; ++i) {
      (*out)[i] = out_jet_[i].a;
      if (A != nullptr) A->row(i) = out_jet_[i].v.template head<kNx>().transpose();
      if (B != nullptr) B->row(i) = out_jet_[i].v.template tail<kNu>().transpose();
    }
    return true;
  }

  Model model_;
  Discretization discretization_;
  Eigen::Matrix<Jet, kNx, 1> x_jet_;
  Eigen::Matrix<Jet, kNu, 1> u_jet_;
  Eigen::Matrix<Jet, kNx, 1> out_jet_;
};

// Out of the class so that a program that includes this header calls the
// library's compiled copy for TwoLinkArm (below).
template <class Model>
bool AutoDiffDynamics<Model>::Continuous(const State& x, const Input& u, State* xdot,
                                         StateMatrix* A, InputMatrix* B) {
  return Evaluate([this](const auto* xs, const auto* us, auto* out) { return model_(xs, us, out); },
                  x, u, xdot, A, B);
}

template <class Model>
bool AutoDiffDynamics<Model>::Discrete(const State& x, const Input& u, State* x_next,
                                       StateMatrix* A, InputMatrix* B) {
  return Evaluate(
      [this](const auto* xs, const auto* us, auto* out) {
        return Discretize(model_, discretization_, xs, us, out);
      },
      x, u, x_next, A, B);
}

// Compiled once, for the toolkit's arm, in the library (lib/src/model/autodiff_dynamics.cc):
// every program then runs the same code, whatever its own translation unit
// would inline (a large one, a benchmark's, measured 1.6x slower).
extern template class AutoDiffDynamics<TwoLinkArm>;

}  // namespace nmpc

#endif  // NMPC_MODEL_AUTODIFF_DYNAMICS_H_
