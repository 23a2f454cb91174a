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
// which is the exact derivative of the whole prediction. No allocation.
#ifndef NMPC_CONTROL_TRACKING_RESIDUAL_H_
#define NMPC_CONTROL_TRACKING_RESIDUAL_H_

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "nmpc/control/controller.h"
#include "nmpc/control/error_state.h"
#include "nmpc/control/learned_correction.h"
#include "nmpc/model/autodiff_dynamics.h"

namespace nmpc {

template <class Model>
class TrackingResidual {
 public:
  static constexpr int kNq = Model::kNq, kNx = Model::kNx, kNz = 3 * kNq;
  using State = Eigen::Matrix<double, kNx, 1>;
  using Joints = JointVector<Model, double>;
  using Dynamics = AutoDiffDynamics<Model>;

  // `weights` must be valid for the model (StageWeights::IsValid).
  TrackingResidual(const Model& nominal, int horizon, const Discretization& discretization,
                   const StageWeights& weights,
                   std::shared_ptr<const VelocityCorrection<Model>> forward = nullptr)
      : dyn_(nominal, discretization), forward_(std::move(forward)), p_(horizon) {
    sqrt_q_ = weights.state.cwiseSqrt();
    sqrt_r_ = weights.input.cwiseSqrt().replicate(p_, 1);
    S_.setZero(kNx, kNq * p_);
    S_tmp_.setZero(kNx, kNq * p_);
    Sz_.setZero(kNq, kNq * p_);
    states_.resize(p_ + 1);
  }

  int horizon() const { return p_; }
  int input_size() const { return kNq * p_; }
  int residual_size() const { return (kNz + kNq) * p_; }
  // x_{k+j}, j = 0 .. p, of the last Evaluate.
  const State& predicted_state(int j) const { return states_[j]; }

  // r(U) and, if J != nullptr, dr/dU, from the state x and integral state
  // zeta. r and J must be sized residual_size() and residual_size() x
  // input_size(). False when the model or correction fails or is not finite.
  bool Evaluate(const State& x, const Joints& zeta, const ReferencePreview<Model>& preview,
                const Eigen::VectorXd& U, Eigen::VectorXd* r, Eigen::MatrixXd* J) {
    State xj = x, next;
    states_[0] = x;
    Joints zj = zeta;
    typename Dynamics::StateMatrix A;
    typename Dynamics::InputMatrix B;
    const auto sq_e = sqrt_q_.template segment<kNq>(0).asDiagonal();
    const auto sq_de = sqrt_q_.template segment<kNq>(kNq).asDiagonal();
    const auto sq_zeta = sqrt_q_.template segment<kNq>(2 * kNq).asDiagonal();
    if (J != nullptr) {
      S_.setZero();
      Sz_.setZero();
      J->setZero();
      J->bottomRows(kNq * p_).diagonal() = sqrt_r_;  // d(sqrt(R) u)/dU
    }
    for (int j = 0; j < p_; ++j) {
      const int c = j * kNq;  // columns of u_0 .. u_{j-1} are 0 .. c-1
      const auto u = U.template segment<kNq>(c);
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
        Sz_.leftCols(c) -= S_.topRows(kNq).leftCols(c);
        S_tmp_.leftCols(c).noalias() = A * S_.leftCols(c);
        S_.leftCols(c) = S_tmp_.leftCols(c);
        S_.middleCols(c, kNq) = B;
        auto rows = J->middleRows(j * kNz, kNz);
        rows.topRows(kNq).leftCols(c + kNq).noalias() =
            -(sq_e * S_.topRows(kNq).leftCols(c + kNq));
        rows.middleRows(kNq, kNq).leftCols(c + kNq).noalias() =
            -(sq_de * S_.bottomRows(kNq).leftCols(c + kNq));
        rows.bottomRows(kNq).leftCols(c + kNq).noalias() = sq_zeta * Sz_.leftCols(c + kNq);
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

 private:
  Dynamics dyn_;
  std::shared_ptr<const VelocityCorrection<Model>> forward_;
  int p_;
  Eigen::Matrix<double, kNz, 1> sqrt_q_;
  Eigen::VectorXd sqrt_r_;
  Eigen::MatrixXd S_, S_tmp_, Sz_;
  std::vector<State, Eigen::aligned_allocator<State>> states_;
};

}  // namespace nmpc

#endif  // NMPC_CONTROL_TRACKING_RESIDUAL_H_
