// Hybrid MPC: linear optimisation over the feedback-linearized error state,
// with predictions from the nominal nonlinear model (paper section IV-C,
// Algorithm 1). The formulation implemented, derived in docs/controllers.md:
//
// Linear model. With tau = M^(q) v + C^ + G^ + F^ the nominal arm obeys
// ddq = v. Holding v_j over [t_j, t_j + dt) gives, on z = (e, de, zeta),
//   z_{j+1} = F z_j + G v_j + d_j,
//   F = [I dt I 0; 0 I 0; I 0 I],  G = [-dt^2/2 I; -dt I; 0],
// where d_j depends on the reference only. Stacking Z = (z_{k+1} .. z_{k+p})
// and V = (v_k .. v_{k+p-1}): dZ/dV = M, block (i, j) = F^{i-j} G for j <= i.
//
// Nonlinear prediction. From the measured x_k and zeta_k, the warm start
// V^ (the previous optimum shifted by one interval, its last entry repeated;
// zero at the first step) is mapped to torques through the nominal inverse
// dynamics and rolled out through the nominal RK4 map, giving Z^.
//
// Linear optimisation. Z(V^ + dV) ~= Z^ + M dV, so minimising
// (Z^ + M dV)' Q (Z^ + M dV) + (V^ + dV)' R (V^ + dV) gives
//   dV* = K (M' Q Z^ + R V^),   K = -(M' Q M + R)^{-1}     (paper eq. 27)
// with K M' Q and K R precomputed at set-up. The applied torque is
// tau_k = M^(q_k) v*_k + C^ + G^ + F^ with v*_k the first entry of V^ + dV*.
// (The paper's L dz_k term moves its prediction to the new state; this
// prediction starts from the measured state, so it needs no such term.)
//
// Torque limits (options.torque_limit). Along the prediction the torque is
// affine in the commanded acceleration, tau_j = M^(q^_j) v_j + c_j, with
// M^ and c_j frozen at the predicted states (c_j = tau^_j - M^_j v^_j). If the
// unconstrained optimum V* keeps every |tau_j| within the limits it is the
// answer; otherwise the QP is solved in torque coordinates W = T V + c
// (T = blockdiag(M^_j)), where the limits are a box:
//   min_W 1/2 W' T^-T H T^-1 W - (T^-T H (T^-1 c + V^ + dV*))' W,  -L <= W <= L,
// H = M'QM + R, by the projected-Newton box QP of box_qp.h, and
// V = T^-1 (W - c). The applied torque is then clipped to the limits (the
// linearisation is exact at j = 0 but for the GP's dependence on v).
//
// GP-MPC (paper V-C): a learned forward correction is added to every
// predicted step (eq. 36), and the applied torque uses a learned inverse
// correction, a = v*_k - eta_ID(x_k, v*_k) (eq. 34). Either may be absent.
#ifndef NMPC_CONTROL_HYBRID_MPC_H_
#define NMPC_CONTROL_HYBRID_MPC_H_

#include <memory>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>

#include "nmpc/control/box_qp.h"
#include "nmpc/control/controller.h"
#include "nmpc/control/error_state.h"
#include "nmpc/control/fallback.h"
#include "nmpc/control/learned_correction.h"
#include "nmpc/model/integrator.h"

namespace nmpc {

struct HybridMpcOptions : PredictionOptions {
  // Paper tuning: Q = diag(1, 1, 4, 4, 3, 3) on (e, de, zeta), R = diag(0.002, 0.002) on v.
  HybridMpcOptions() { weights = {Diagonal({1, 1, 4, 4, 3, 3}), Diagonal({0.002, 0.002})}; }
  // With a learned inverse correction: also use it to turn the predicted
  // accelerations into torques, as the applied torque is (true), or predict
  // with the nominal conversion as the paper's Algorithm 1 writes (false).
  bool inverse_in_prediction = true;
  // torque_limit: the torque along the prediction, linearised, is a box
  // constraint of the QP (see above); the applied torque is also clipped.
  // Projected-Newton iterations of that QP; a step whose QP stops at the
  // cap uses its feasible iterate and reports max_iterations.
  int max_qp_iterations = 50;

  bool IsValid(int joints, std::string* why) const;
};

template <class Model>
class HybridMpc : public Controller<Model> {
 public:
  static constexpr int kNq = Model::kNq, kNz = 3 * kNq;
  using typename Controller<Model>::State;
  using typename Controller<Model>::Joints;

  // Validates (std::invalid_argument) and precomputes the gains.
  HybridMpc(const Model& nominal, const HybridMpcOptions& options,
            std::shared_ptr<const VelocityCorrection<Model>> forward = nullptr,
            std::shared_ptr<const AccelerationCorrection<Model>> inverse = nullptr)
      : nominal_(nominal),
        options_(options),
        forward_(std::move(forward)),
        inverse_(std::move(inverse)) {
    this->set_name(forward_ || inverse_ ? "gp_mpc" : "mpc");
    std::string why;
    if (!options.IsValid(kNq, &why)) throw std::invalid_argument("HybridMpcOptions: " + why);
    p_ = options.horizon;
    limit_ = TorqueLimitOrInfinity<kNq>(options.torque_limit);
    constrained_ = options.torque_limit.size() != 0;
    BuildGains();
    if (constrained_) {
      const int nu = kNq * p_;
      T_.setZero(kNq, nu);
      Tinv_.setZero(kNq, nu);
      c_.setZero(nu);
      e_.setZero(nu);
      he_.setZero(nu);
      gw_.setZero(nu);
      lo_ = -limit_.replicate(p_, 1);  // the box in torque coordinates
      hi_ = limit_.replicate(p_, 1);
      W_.setZero(nu);
      Hw_.setZero(nu, nu);
    }
    Z_.setZero(kNz * p_);
    V_.setZero(kNq * p_);
    dV_.setZero(kNq * p_);
    Z_lin_.setZero(kNz * p_);
    Reset();
  }

  int horizon() const override { return p_; }
  void Reset() override {
    V_.setZero();
    zeta_.setZero();
    has_previous_ = false;
  }

  // zeta_k that the next step uses (sum of the measured position errors).
  const Joints& integral_state() const { return zeta_; }
  // The commanded accelerations the next step starts from (shifted optimum).
  const Eigen::VectorXd& warm_start() const { return V_; }

  // dZ/dV of the linear error model (kNz p x kNq p).
  const Eigen::MatrixXd& prediction_matrix() const { return M_; }

  // The nonlinear prediction Z (kNz p) of the error state for the commanded
  // accelerations V (kNq p), from x and the integral state zeta. False when
  // the nominal model fails or gives a non-finite value.
  // With T and c: also the torque along the prediction, affine in V,
  // tau_j = T_j v_j + c_j (T: kNq x kNq p, c: kNq p).
  bool Predict(const State& x, const Joints& zeta, const ReferencePreview<Model>& preview,
               const Eigen::VectorXd& V, Eigen::VectorXd* Z,
               Eigen::Matrix<double, kNq, Eigen::Dynamic>* T = nullptr,
               Eigen::VectorXd* c = nullptr) const {
    State xj = x, next;
    Joints zj = zeta, tau;
    for (int j = 0; j < p_; ++j) {
      const Joints q = xj.template head<kNq>(), dq = xj.template tail<kNq>();
      Joints a = V.template segment<kNq>(j * kNq);
      if (inverse_ && options_.inverse_in_prediction) {
        Joints eta;
        if (!inverse_->Evaluate(xj, a, &eta)) return false;
        a -= eta;
      }
      tau = TorqueFromAcceleration<Model, double>(nominal_, q, dq, a);
      if (T != nullptr && c != nullptr) {
        // tau_j = M^_j v_j + c_j along the prediction (c_j = tau^_j - M^_j v^_j).
        const Eigen::Matrix<double, kNq, kNq> Mj = nominal_.MassMatrix(q);
        T->template middleCols<kNq>(j * kNq) = Mj;
        c->template segment<kNq>(j * kNq) = tau - Mj * V.template segment<kNq>(j * kNq);
      }
      if (!Discretize(nominal_, options_.discretization, xj.data(), tau.data(), next.data()) ||
          !next.allFinite()) {
        return false;
      }
      if (forward_) {
        Joints eta;
        if (!forward_->Evaluate(xj, tau, &eta, nullptr)) return false;
        next.template tail<kNq>() += eta;
      }
      zj += preview[j].q - q;
      xj = next;
      ErrorState<Model>(xj, preview[j + 1], zj, Z->template segment<kNz>(j * kNz));
    }
    return true;
  }

  StepSummary Step(const State& x, const ReferencePreview<Model>& preview,
                   Joints* tau) override {
    StepSummary s;
    const Joints q = x.template head<kNq>(), dq = x.template tail<kNq>();
    if (!IsFiniteInput(x, preview, p_ + 1)) {
      s.status = Status::kInvalidInput;
      s.message = "non-finite state or reference, or preview too short";
    } else if (!Predict(x, zeta_, preview, V_, &Z_, constrained_ ? &T_ : nullptr, &c_)) {
      s.status = Status::kModelFailure;
      s.message = "nominal prediction failed or is not finite";
    } else {
      dV_.noalias() = gain_z_ * Z_;
      dV_.noalias() += gain_v_ * V_;
      if (constrained_ && !WithinLimits()) {
        bool capped = false;
        if (!SolveConstrained(&capped)) {
          s.status = Status::kSolverFailure;
          s.message = "torque-constrained QP failed";
          return Fail(x, preview, tau, s);
        }
        s.qp_iterations = box_qp_.iterations();
        if (capped) {
          s.status = Status::kMaxIterations;
          s.message = "torque-constrained QP stopped at max_qp_iterations";
        }
      }
      V_ += dV_;
      Joints a = V_.template head<kNq>(), eta = Joints::Zero();
      if (inverse_ && !inverse_->Evaluate(x, a, &eta)) eta.setConstant(NAN);
      a -= eta;
      *tau = TorqueFromAcceleration<Model, double>(nominal_, q, dq, a)
                 .cwiseMax(-limit_)
                 .cwiseMin(limit_);
      if (tau->allFinite()) {
        Z_lin_ = Z_;
        Z_lin_.noalias() += M_ * dV_;
        s.cost = Z_lin_.dot(q_diag_.cwiseProduct(Z_lin_)) + V_.dot(r_diag_.cwiseProduct(V_));
        zeta_ += preview[0].q - q;
        ShiftPlan<kNq>(&V_);
        previous_ = *tau;
        has_previous_ = true;
        return s;
      }
      s.status = Status::kModelFailure;
      s.message = "nominal inverse dynamics is not finite";
    }
    return Fail(x, preview, tau, s);
  }

  // The last torque-constrained QP (in torque coordinates) and its solution,
  // for tests and benchmarks; qp_active() is false when the unconstrained
  // optimum kept the limits.
  bool qp_active() const { return qp_active_; }
  const Eigen::MatrixXd& qp_hessian() const { return Hw_; }
  const Eigen::VectorXd& qp_gradient() const { return gw_; }
  const Eigen::VectorXd& qp_lower() const { return lo_; }
  const Eigen::VectorXd& qp_upper() const { return hi_; }
  const Eigen::VectorXd& qp_solution() const { return W_; }

 private:
  StepSummary Fail(const State& x, const ReferencePreview<Model>& preview, Joints* tau,
                   const StepSummary& s) {
    V_.setZero();
    AccumulateError(x, preview, &zeta_);
    *tau = FallbackTorque(nominal_, Joints(x.template head<kNq>()),
                          has_previous_ ? &previous_ : nullptr, limit_);
    return s;
  }

  // True when the torques of V_ + dV_ along the prediction are within the
  // limits; also sets W_ to them.
  bool WithinLimits() {
    qp_active_ = false;
    bool ok = true;
    for (int j = 0; j < p_; ++j) {
      const int c = j * kNq;
      const Joints w = T_.template middleCols<kNq>(c) *
                           (V_.template segment<kNq>(c) + dV_.template segment<kNq>(c)) +
                       c_.template segment<kNq>(c);
      W_.template segment<kNq>(c) = w;
      ok = ok && (w.array().abs() <= limit_.array()).all();
    }
    return ok;
  }

  // The QP in torque coordinates, started from the clipped unconstrained
  // torques W_; leaves dV_ = T^-1 (W - c) - V_. False when the QP cannot be
  // solved; *capped when it stopped at max_qp_iterations (its feasible
  // iterate is used).
  bool SolveConstrained(bool* capped) {
    qp_active_ = true;
    for (int j = 0; j < p_; ++j) {
      const Eigen::Matrix<double, kNq, kNq> Mj = T_.template middleCols<kNq>(j * kNq);
      const Eigen::Matrix<double, kNq, kNq> inv = Mj.inverse();
      if (!inv.allFinite()) return false;
      Tinv_.template middleCols<kNq>(j * kNq) = inv;
      // e = T^-1 c + V^ + dV*: what the unconstrained optimum's torque maps back to.
      e_.template segment<kNq>(j * kNq) = inv * c_.template segment<kNq>(j * kNq) +
                                          V_.template segment<kNq>(j * kNq) +
                                          dV_.template segment<kNq>(j * kNq);
    }
    // Hw = T^-T H T^-1 and gw = -T^-T H e, block by block.
    he_.noalias() = H_ * e_;
    for (int a = 0; a < p_; ++a) {
      const auto ia = Tinv_.template middleCols<kNq>(a * kNq);
      gw_.template segment<kNq>(a * kNq) = -(ia.transpose() * he_.template segment<kNq>(a * kNq));
      for (int b = 0; b < p_; ++b) {
        Hw_.template block<kNq, kNq>(a * kNq, b * kNq) =
            ia.transpose() * H_.template block<kNq, kNq>(a * kNq, b * kNq) *
            Tinv_.template middleCols<kNq>(b * kNq);
      }
    }
    const BoxQp::Result qp = box_qp_.Solve(Hw_, gw_, lo_, hi_, &W_);
    *capped = qp == BoxQp::Result::kMaxIterations;
    if (qp == BoxQp::Result::kNotPositiveDefinite || !W_.allFinite()) return false;
    for (int j = 0; j < p_; ++j) {
      const int c = j * kNq;
      dV_.template segment<kNq>(c) =
          Tinv_.template middleCols<kNq>(c) * (W_.template segment<kNq>(c) - c_.template segment<kNq>(c)) -
          V_.template segment<kNq>(c);
    }
    return true;
  }

  void BuildGains() {
    const double dt = options_.discretization.dt;
    using Mat = Eigen::Matrix<double, kNz, kNz>;
    const auto I = Eigen::Matrix<double, kNq, kNq>::Identity();
    Mat F = Mat::Zero();
    F.template block<kNq, kNq>(0, 0) = I;
    F.template block<kNq, kNq>(0, kNq) = dt * I;
    F.template block<kNq, kNq>(kNq, kNq) = I;
    F.template block<kNq, kNq>(2 * kNq, 0) = I;
    F.template block<kNq, kNq>(2 * kNq, 2 * kNq) = I;
    Eigen::Matrix<double, kNz, kNq> G = Eigen::Matrix<double, kNz, kNq>::Zero();
    G.template block<kNq, kNq>(0, 0) = -0.5 * dt * dt * I;
    G.template block<kNq, kNq>(kNq, 0) = -dt * I;

    M_.setZero(kNz * p_, kNq * p_);
    Eigen::Matrix<double, kNz, kNq> FiG = G;  // F^(i-j) G
    for (int d = 0; d < p_; ++d) {
      for (int j = 0; j + d < p_; ++j) {
        M_.template block<kNz, kNq>((j + d) * kNz, j * kNq) = FiG;
      }
      FiG = F * FiG;
    }
    q_diag_ = options_.weights.state.replicate(p_, 1);
    r_diag_ = options_.weights.input.replicate(p_, 1);
    const Eigen::MatrixXd MtQ = M_.transpose() * q_diag_.asDiagonal();
    Eigen::MatrixXd H = MtQ * M_;
    H.diagonal() += r_diag_;
    H_ = H;
    const Eigen::LLT<Eigen::MatrixXd> llt(H);  // H is positive definite: R > 0
    gain_z_ = -llt.solve(MtQ);
    gain_v_ = -llt.solve(Eigen::MatrixXd(r_diag_.asDiagonal()));
  }

  Model nominal_;
  HybridMpcOptions options_;
  std::shared_ptr<const VelocityCorrection<Model>> forward_;
  std::shared_ptr<const AccelerationCorrection<Model>> inverse_;
  int p_ = 0;
  Joints limit_;
  Eigen::MatrixXd M_, gain_z_, gain_v_, H_;
  // The torque-constrained QP (sized only with limits).
  bool constrained_ = false, qp_active_ = false;
  Eigen::Matrix<double, kNq, Eigen::Dynamic> T_, Tinv_;
  Eigen::VectorXd c_, e_, he_, gw_, lo_, hi_, W_;
  Eigen::MatrixXd Hw_;
  BoxQp box_qp_{options_.torque_limit.size() != 0 ? kNq * options_.horizon : 1,
                options_.max_qp_iterations};
  Eigen::VectorXd q_diag_, r_diag_;
  Eigen::VectorXd Z_, V_, dV_, Z_lin_;
  Joints zeta_ = Joints::Zero(), previous_ = Joints::Zero();
  bool has_previous_ = false;
};

}  // namespace nmpc

#endif  // NMPC_CONTROL_HYBRID_MPC_H_
