// The tracking residual of the predictive controllers over the torques, and
// its condensed sensitivity (shared by GaussNewtonNmpc and IpoptNmpc).
//
// Decision variable U = (u_k .. u_{k+p-1}). From the measured x_k and zeta_k
// the nominal map predicts x_{k+j+1} = Phi^(x_{k+j}, u_{k+j}) (plus a learned
// velocity correction, if given), zeta_{k+j+1} = zeta_{k+j} + e_{k+j}, and
//   r(U) = ( sqrt(Q) z_{k+1}, ..., sqrt(Q) z_{k+p},  sqrt(R) u_k, ..., sqrt(R) u_{k+p-1} )
// with z = (e, de, zeta) (error_state.h), so |r|^2 is exactly SCENARIO.md's
// cost. Its Jacobian J = dr/dU chains the per-stage Jet Jacobians
// A_j = dPhi/dx, B_j = dPhi/du (plus the correction's):
//   S_{j+1} = dx_{j+1}/dU = A_j S_j + [0 .. B_j .. 0],
//   dzeta_{j+1}/dU = dzeta_j/dU - S_j(q rows),
// which is the exact derivative of the whole prediction; with
// dx_0/dx = I the same recursion gives dr/dx, the initial-value sensitivity
// of the real-time iteration. No allocation.
#ifndef NMPC_CONTROL_TRACKING_RESIDUAL_H_
#define NMPC_CONTROL_TRACKING_RESIDUAL_H_

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "nmpc/control/controller.h"
#include "nmpc/control/error_state.h"
#include "nmpc/control/learned_correction.h"
#include "nmpc/model/autodiff_dynamics.h"
#include "nmpc/model/two_link_arm.h"

namespace nmpc {

template <class Model>
class TrackingResidual {
 public:
  static constexpr int kNq = Model::kNq, kNx = Model::kNx, kNz = 3 * kNq;
  using State = Eigen::Matrix<double, kNx, 1>;
  using Joints = JointVector<Model, double>;
  using Dynamics = AutoDiffDynamics<Model>;
  using StateMatrix = typename Dynamics::StateMatrix;
  using InputMatrix = typename Dynamics::InputMatrix;
  using StateJacobian = Eigen::Matrix<double, Eigen::Dynamic, kNx>;     // dr/dx
  using InitialValueGain = Eigen::Matrix<double, Eigen::Dynamic, kNx>;  // J' dr/dx

  // `weights` must be valid for the model (StageWeights::IsValid).
  TrackingResidual(const Model& nominal, int horizon, const Discretization& discretization,
                   const StageWeights& weights,
                   std::shared_ptr<const VelocityCorrection<Model>> forward = nullptr)
      : dyn_(nominal, discretization), forward_(std::move(forward)), p_(horizon) {
    sqrt_q_ = weights.state.cwiseSqrt();
    sqrt_r_ = weights.input.cwiseSqrt().replicate(p_, 1);
    S_.setZero(kNx, kNq * p_);
    Sz_.setZero(kNq, kNq * p_);
    states_.resize(p_ + 1);
  }

  int horizon() const { return p_; }
  int input_size() const { return kNq * p_; }
  int residual_size() const { return (kNz + kNq) * p_; }
  // x_{k+j}, j = 0 .. p, of the last Evaluate.
  const State& predicted_state(int j) const { return states_[j]; }
  // With keep = true, each Evaluate with J also stores dx_{k+j+1}/dU for
  // j = 0 .. p-1 as block rows (kNx p x kNq p): for constraints on the
  // predicted states (IpoptNmpc::AddStageConstraint).
  void KeepStateSensitivities(bool keep) {
    keep_ = keep;
    if (keep) state_sensitivities_.setZero(kNx * p_, kNq * p_);
  }
  const Eigen::MatrixXd& state_sensitivities() const { return state_sensitivities_; }

  // r(U) and, if J != nullptr, dr/dU, from the state x and integral state
  // zeta; if Jx != nullptr also dr/dx (the initial-value sensitivity of the
  // real-time iteration; needs J). r, J and Jx must be sized residual_size(),
  // residual_size() x input_size() and residual_size() x kNx. False when the
  // model or correction fails or is not finite.
  bool Evaluate(const State& x, const Joints& zeta, const ReferencePreview<Model>& preview,
                const Eigen::VectorXd& U, Eigen::VectorXd* r, Eigen::MatrixXd* J,
                StateJacobian* Jx = nullptr);

  // The Gauss-Newton system g = J'r and (if H != nullptr) H = J'J of a J
  // from Evaluate, from its structure: the state rows of stage j depend on
  // u_0 .. u_j only, the input rows are diagonal. Sums of fixed-size
  // kNz x kNq blocks (about a fifth of the dense product's work at p = 10).
  void NormalEquations(const Eigen::MatrixXd& J, const Eigen::VectorXd& r, Eigen::MatrixXd* H,
                       Eigen::VectorXd* g) const;

  // K = J' Jx (input_size() x kNx), the cross term of the real-time
  // iteration: the gradient at x + dx is J'r + K dx to first order.
  void CrossTerm(const Eigen::MatrixXd& J, const StateJacobian& Jx, InitialValueGain* K) const;

 private:
  // The rows of stage j's error state in J, columns of u_i (zero for i > j).
  static auto StageBlock(const Eigen::MatrixXd& J, int j, int i) {
    return J.template block<kNz, kNq>(j * kNz, i * kNq);
  }

  Dynamics dyn_;
  std::shared_ptr<const VelocityCorrection<Model>> forward_;
  int p_;
  Eigen::Matrix<double, kNz, 1> sqrt_q_;
  Eigen::VectorXd sqrt_r_;
  bool keep_ = false;
  Eigen::MatrixXd state_sensitivities_;
  Eigen::MatrixXd S_, Sz_;              // dx_j/dU, dzeta_j/dU
  StateMatrix X_;                       // dx_j/dx_0
  Eigen::Matrix<double, kNq, kNx> Zx_;  // dzeta_j/dx_0
  std::vector<State, Eigen::aligned_allocator<State>> states_;
};

// The heavy members, out of the class so that a program that includes this
// header calls the library's compiled copy for TwoLinkArm (below).

template <class Model>
bool TrackingResidual<Model>::Evaluate(const typename TrackingResidual<Model>::State& x,
                                       const typename TrackingResidual<Model>::Joints& zeta,
                                       const ReferencePreview<Model>& preview,
                                       const Eigen::VectorXd& U, Eigen::VectorXd* r,
                                       Eigen::MatrixXd* J,
                                       typename TrackingResidual<Model>::StateJacobian* Jx) {
  State xj = x, next;
  states_[0] = x;
  Joints zj = zeta;
  typename Dynamics::StateMatrix A;
  typename Dynamics::InputMatrix B;
  const auto sq_e = sqrt_q_.template segment<kNq>(0).asDiagonal();
  const auto sq_de = sqrt_q_.template segment<kNq>(kNq).asDiagonal();
  const auto sq_zeta = sqrt_q_.template segment<kNq>(2 * kNq).asDiagonal();
  const bool with_x = J != nullptr && Jx != nullptr;
  if (J != nullptr) {
    // The input rows: d(sqrt(R) u)/dU, diagonal. The state rows are
    // written block by block below, zeros above the block diagonal too.
    J->bottomRows(kNq * p_).setZero();
    J->bottomRows(kNq * p_).diagonal() = sqrt_r_;
    Sz_.setZero();  // S_'s blocks are written before they are read
    X_.setIdentity();
    Zx_.setZero();
  }
  if (with_x) Jx->setZero();
  for (int j = 0; j < p_; ++j) {
    const auto u = U.template segment<kNq>(j * kNq);
    zj += preview[j].q - xj.template head<kNq>();
    if (J == nullptr) {
      if (!dyn_.Discrete(xj, u, &next)) return false;
      if (forward_) {
        Joints eta;
        if (!forward_->Evaluate(xj, u, &eta, nullptr)) return false;
        next.template tail<kNq>() += eta;
      }
    } else {
      if (!dyn_.Discrete(xj, u, &next, &A, &B)) return false;
      if (forward_) {
        Joints eta;
        typename VelocityCorrection<Model>::Jacobian dj;
        if (!forward_->Evaluate(xj, u, &eta, &dj)) return false;
        next.template tail<kNq>() += eta;
        A.template bottomRows<kNq>() += dj.template leftCols<kNx>();
        B.template bottomRows<kNq>() += dj.template rightCols<kNq>();
      }
      // Block by block, in fixed sizes: dx_{j+1}/du_i = A_j dx_j/du_i for
      // i < j, B_j for i = j; dzeta_{j+1}/du_i = dzeta_j/du_i - dq_j/du_i.
      for (int i = 0; i < j; ++i) {
        auto s = S_.template block<kNx, kNq>(0, i * kNq);
        Sz_.template block<kNq, kNq>(0, i * kNq) -= s.template topRows<kNq>();
        const InputMatrix a_s = A * s;
        s = a_s;
      }
      S_.template block<kNx, kNq>(0, j * kNq) = B;
      if (keep_) {
        state_sensitivities_.block(j * kNx, 0, kNx, (j + 1) * kNq) = S_.leftCols((j + 1) * kNq);
      }
      if (with_x) {
        Zx_ -= X_.template topRows<kNq>();
        const StateMatrix a_x = A * X_;
        X_ = a_x;
      }
      for (int i = j + 1; i < p_; ++i) J->template block<kNz, kNq>(j * kNz, i * kNq).setZero();
      for (int i = 0; i <= j; ++i) {
        const auto s = S_.template block<kNx, kNq>(0, i * kNq);
        auto rows = J->template block<kNz, kNq>(j * kNz, i * kNq);
        rows.template topRows<kNq>().noalias() = -(sq_e * s.template topRows<kNq>());
        rows.template middleRows<kNq>(kNq).noalias() = -(sq_de * s.template bottomRows<kNq>());
        rows.template bottomRows<kNq>().noalias() =
            sq_zeta * Sz_.template block<kNq, kNq>(0, i * kNq);
      }
      if (with_x) {
        auto rows = Jx->template middleRows<kNz>(j * kNz);
        rows.template topRows<kNq>().noalias() = -(sq_e * X_.template topRows<kNq>());
        rows.template middleRows<kNq>(kNq).noalias() = -(sq_de * X_.template bottomRows<kNq>());
        rows.template bottomRows<kNq>().noalias() = sq_zeta * Zx_;
      }
    }
    xj = next;
    states_[j + 1] = xj;
    Eigen::Matrix<double, kNz, 1> z;
    ErrorState<Model>(xj, preview[j + 1], zj, z);
    r->template segment<kNz>(j * kNz) = sqrt_q_.cwiseProduct(z);
  }
  r->tail(kNq * p_) = sqrt_r_.cwiseProduct(U);
  return r->allFinite();
}

template <class Model>
void TrackingResidual<Model>::NormalEquations(const Eigen::MatrixXd& J, const Eigen::VectorXd& r,
                                              Eigen::MatrixXd* H, Eigen::VectorXd* g) const {
  for (int a = 0; a < p_; ++a) {
    Joints ga = Joints::Zero();
    for (int j = a; j < p_; ++j) {
      ga.noalias() += StageBlock(J, j, a).transpose() * r.template segment<kNz>(j * kNz);
    }
    g->template segment<kNq>(a * kNq) = ga;
    if (H == nullptr) continue;
    for (int b = 0; b <= a; ++b) {
      Eigen::Matrix<double, kNq, kNq> h = Eigen::Matrix<double, kNq, kNq>::Zero();
      for (int j = a; j < p_; ++j) {
        h.noalias() += StageBlock(J, j, a).transpose() * StageBlock(J, j, b);
      }
      H->template block<kNq, kNq>(a * kNq, b * kNq) = h;
      if (b != a) H->template block<kNq, kNq>(b * kNq, a * kNq) = h.transpose();
    }
  }
  g->noalias() += sqrt_r_.cwiseProduct(r.tail(kNq * p_));
  if (H != nullptr) H->diagonal() += sqrt_r_.cwiseAbs2();
}

template <class Model>
void TrackingResidual<Model>::CrossTerm(
    const Eigen::MatrixXd& J, const typename TrackingResidual<Model>::StateJacobian& Jx,
    typename TrackingResidual<Model>::InitialValueGain* K) const {
  for (int a = 0; a < p_; ++a) {
    Eigen::Matrix<double, kNq, kNx> k = Eigen::Matrix<double, kNq, kNx>::Zero();
    for (int j = a; j < p_; ++j) {
      k.noalias() += StageBlock(J, j, a).transpose() * Jx.template middleRows<kNz>(j * kNz);
    }
    K->template middleRows<kNq>(a * kNq) = k;
  }
}

// Compiled once, for the toolkit's arm, in the library (lib/src/control/tracking_residual.cc):
// every program then runs the same code, whatever its own translation unit
// would inline (a large one, a benchmark's, measured 1.6x slower).
extern template class TrackingResidual<TwoLinkArm>;

}  // namespace nmpc

#endif  // NMPC_CONTROL_TRACKING_RESIDUAL_H_
