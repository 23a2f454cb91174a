// The paper's joint-tracking NMPC (SCENARIO.md "The predictive controllers'
// cost") as one optimal-control problem of the ocp layer (ocp/problem.h).
//
// Augmented state X = (q, dq, zeta) (the integral state is a state), input
// tau, per-stage parameter p_k = (q_ref(t_k), dq_ref(t_k)). Dynamics:
//   (q, dq)_{k+1} = Phi^(q_k, dq_k, tau_k) + (0, eta_FD(x_k, tau_k))   (nominal RK4, GP)
//   zeta_{k+1}    = zeta_k + q_ref(t_k) - q_k
// Residuals: r_k = (sqrt(Q) z_k, sqrt(R) tau_k), r_N = sqrt(Q) z_N, with
// z_k = (q_ref(t_k) - q_k, dq_ref(t_k) - dq_k, zeta_k). Its cost is the
// paper's (the z_0 term is a constant: x_0 is the measurement).
//
// The dynamics' Jacobians come from the library's compiled AutoDiffDynamics
// of the model (width kNx + kNu Jets, not the augmented width) plus the
// zeta rows, and the GP's analytic Jacobian (DynamicsJacobian); the Jet
// path of Dynamics (checks, other solvers) carries the GP's first
// derivatives by the chain rule, so nested Jets see no GP curvature.
#ifndef NMPC_CONTROL_TRACKING_PROBLEM_H_
#define NMPC_CONTROL_TRACKING_PROBLEM_H_

#include <cmath>
#include <memory>

#include <Eigen/Core>
#include <ceres/jet.h>

#include "nmpc/control/controller.h"
#include "nmpc/control/error_state.h"
#include "nmpc/control/learned_correction.h"
#include "nmpc/model/autodiff_dynamics.h"
#include "nmpc/ocp/constraints.h"

namespace nmpc {

namespace tracking_detail {
// eta(x, u) as Jets from its value and Jacobian: d eta = J d(x, u).
template <class Model, typename T>
bool CorrectionAsScalar(const VelocityCorrection<Model>& c, const T* x, const T* u, T* eta) {
  constexpr int kNx = Model::kNx, kNq = Model::kNq;
  typename VelocityCorrection<Model>::State xv;
  JointVector<Model, double> uv, e;
  for (int i = 0; i < kNx; ++i) xv[i] = ValuePart(x[i]);
  for (int i = 0; i < kNq; ++i) uv[i] = ValuePart(u[i]);
  if constexpr (std::is_same_v<T, double>) {
    if (!c.Evaluate(xv, uv, &e, nullptr)) return false;
    for (int i = 0; i < kNq; ++i) eta[i] = e[i];
  } else {
    typename VelocityCorrection<Model>::Jacobian J;
    if (!c.Evaluate(xv, uv, &e, &J)) return false;
    for (int i = 0; i < kNq; ++i) {
      eta[i] = T(e[i]);
      eta[i].v.setZero();
      for (int j = 0; j < kNx; ++j) eta[i].v += J(i, j) * x[j].v;
      for (int j = 0; j < kNq; ++j) eta[i].v += J(i, kNx + j) * u[j].v;
      // A nested Jet keeps only the first-order part here.
    }
  }
  return true;
}
}  // namespace tracking_detail

template <class Model>
class TrackingProblem {
 public:
  static constexpr int kNq = Model::kNq;
  static constexpr int kNx = 3 * kNq, kNu = kNq, kNr = 4 * kNq, kNrN = 3 * kNq, kNp = 2 * kNq;
  // Its residual is linear in (x, u), with the weights' roots as Jacobian.
  static constexpr bool kConstantResidualJacobian = true;
  using Joints = JointVector<Model, double>;

  TrackingProblem(const Model& nominal, const Discretization& discretization,
                  const StageWeights& weights,
                  std::shared_ptr<const VelocityCorrection<Model>> forward = nullptr)
      : nominal_(nominal),
        discretization_(discretization),
        forward_(std::move(forward)),
        dyn_(nominal, discretization) {
    sqrt_q_ = weights.state.cwiseSqrt();
    sqrt_r_ = weights.input.cwiseSqrt();
  }

  double dt() const { return discretization_.dt; }
  const Model& nominal() const { return nominal_; }

  template <typename T>
  bool Dynamics(const T* x, const T* u, const double* p, T* x_next) const {
    if (!Discretize(nominal_, discretization_, x, u, x_next)) return false;
    if (forward_) {
      T eta[kNq];
      if (!tracking_detail::CorrectionAsScalar(*forward_, x, u, eta)) return false;
      for (int i = 0; i < kNq; ++i) x_next[kNq + i] += eta[i];
    }
    for (int i = 0; i < kNq; ++i) x_next[2 * kNq + i] = x[2 * kNq + i] + (T(p[i]) - x[i]);
    return true;
  }

  // The same map with its Jacobians: the arm's by the library's compiled
  // Jets, the zeta rows and the GP's by hand.
  bool DynamicsJacobian(const double* x, const double* u, const double* p, double* x_next,
                        double* A, double* B) const {
    using ArmState = Eigen::Matrix<double, Model::kNx, 1>;
    const Eigen::Map<const ArmState> xa(x);
    const Eigen::Map<const Joints> ua(u);
    ArmState next;
    typename AutoDiffDynamics<Model>::StateMatrix Aa;
    typename AutoDiffDynamics<Model>::InputMatrix Ba;
    if (!dyn_.Discrete(xa, ua, &next, &Aa, &Ba)) return false;
    if (forward_) {
      Joints eta;
      typename VelocityCorrection<Model>::Jacobian J;
      if (!forward_->Evaluate(xa, ua, &eta, &J)) return false;
      next.template tail<kNq>() += eta;
      Aa.template bottomRows<kNq>() += J.template leftCols<Model::kNx>();
      Ba.template bottomRows<kNq>() += J.template rightCols<kNq>();
    }
    Eigen::Map<Eigen::Matrix<double, kNx, kNx>> Am(A);
    Eigen::Map<Eigen::Matrix<double, kNx, kNu>> Bm(B);
    Eigen::Map<Eigen::Matrix<double, kNx, 1>> xn(x_next);
    xn.template head<Model::kNx>() = next;
    for (int i = 0; i < kNq; ++i) xn[2 * kNq + i] = x[2 * kNq + i] + (p[i] - x[i]);
    Am.setZero();
    Am.template topLeftCorner<Model::kNx, Model::kNx>() = Aa;
    Am.template block<kNq, kNq>(2 * kNq, 0) = -Eigen::Matrix<double, kNq, kNq>::Identity();
    Am.template block<kNq, kNq>(2 * kNq, 2 * kNq).setIdentity();
    Bm.setZero();
    Bm.template topRows<Model::kNx>() = Ba;
    return true;
  }

  template <typename T>
  bool Residual(const T* x, const T* u, const double* p, T* r) const {
    ErrorResidual(x, p, r);
    for (int i = 0; i < kNq; ++i) r[3 * kNq + i] = T(sqrt_r_[i]) * u[i];
    return true;
  }
  // The residual is linear in (x, u): its Jacobian is the weights' roots on
  // a diagonal (-sqrt(Q) for the errors, sqrt(Q) for zeta, sqrt(R) for
  // tau), the Jets' own values, without the Jets.
  bool ResidualJacobian(const double* x, const double* u, const double* p, double* r,
                        double* Jx, double* Ju) const {
    if (!Residual(x, u, p, r)) return false;
    Eigen::Map<Eigen::Matrix<double, kNr, kNx>> jx(Jx);
    Eigen::Map<Eigen::Matrix<double, kNr, kNu>> ju(Ju);
    jx.setZero();
    ju.setZero();
    for (int i = 0; i < 2 * kNq; ++i) jx(i, i) = -sqrt_q_[i];
    for (int i = 2 * kNq; i < 3 * kNq; ++i) jx(i, i) = sqrt_q_[i];
    for (int i = 0; i < kNq; ++i) ju(3 * kNq + i, i) = sqrt_r_[i];
    return true;
  }
  template <typename T>
  bool TerminalResidual(const T* x, const double* p, T* r) const {
    ErrorResidual(x, p, r);
    return true;
  }

 private:
  template <typename T>
  void ErrorResidual(const T* x, const double* p, T* r) const {
    for (int i = 0; i < kNq; ++i) {
      r[i] = T(sqrt_q_[i]) * (T(p[i]) - x[i]);
      r[kNq + i] = T(sqrt_q_[kNq + i]) * (T(p[kNq + i]) - x[kNq + i]);
      r[2 * kNq + i] = T(sqrt_q_[2 * kNq + i]) * x[2 * kNq + i];
    }
  }

  Model nominal_;
  Discretization discretization_;
  std::shared_ptr<const VelocityCorrection<Model>> forward_;
  // The compiled Jet dynamics keep their buffers: mutable through the const
  // call (each solver holds its own copy of the problem).
  mutable AutoDiffDynamics<Model> dyn_;
  Eigen::Matrix<double, 3 * kNq, 1> sqrt_q_;
  Joints sqrt_r_;
};

// What the controllers on this problem (OcpNmpc, OcpIpoptNmpc) share: the
// torque limits (finite entries; none when empty) as input bounds, and the
// preview as the per-stage parameters p_k = (q_ref, dq_ref), k = 0 .. horizon
// (false, nothing set, when the preview is shorter).
template <class Model>
OcpConstraints<TrackingProblem<Model>> TrackingTorqueBounds(const Eigen::VectorXd& torque_limit) {
  OcpConstraints<TrackingProblem<Model>> c;
  for (int i = 0; i < torque_limit.size(); ++i) {
    if (std::isfinite(torque_limit[i])) c.BoundInput(i, -torque_limit[i], torque_limit[i]);
  }
  return c;
}
template <class Model, class Solver>
bool SetTrackingParameters(const ReferencePreview<Model>& preview, int horizon, Solver* solver) {
  if (static_cast<int>(preview.size()) < horizon + 1) return false;
  constexpr int kNq = Model::kNq;
  typename Solver::Parameter p;
  for (int k = 0; k <= horizon; ++k) {
    p.template head<kNq>() = preview[k].q;
    p.template tail<kNq>() = preview[k].dq;
    solver->SetParameter(k, p);
  }
  return true;
}

}  // namespace nmpc

#endif  // NMPC_CONTROL_TRACKING_PROBLEM_H_
