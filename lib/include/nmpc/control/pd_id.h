// PD inverse-dynamics control (paper section III-B, eqs. 4-6):
//
//   v   = Kp e + Kd de + ddq_ref,   e = q_ref - q,  de = dq_ref - dq
//   tau = M^(q) v + C^(q, dq) + G^(q) + F^(dq)     (nominal model)
//
// Kp = diag(wn^2), Kd = diag(2 zeta wn): with an exact model the error obeys
// dde + Kd de + Kp e = 0 (critically damped at the defaults). GP-ID (paper
// eq. 34) passes a learned inverse correction: tau uses a = v - eta_ID(x, v).
//
//   nmpc::PdId<nmpc::TwoLinkArm> pd(nominal_arm, {});   // wn = 3 rad/s, zeta = 1
#ifndef NMPC_CONTROL_PD_ID_H_
#define NMPC_CONTROL_PD_ID_H_

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

#include "nmpc/control/controller.h"
#include "nmpc/control/error_state.h"
#include "nmpc/control/fallback.h"
#include "nmpc/control/learned_correction.h"

namespace nmpc {

struct PdIdOptions {
  double natural_frequency = 3.0;  // wn, rad/s (paper: 3)
  double damping_ratio = 1.0;      // zeta (paper: 1, critical damping)
  // |tau_i| <= torque_limit[i] N m: the command saturates; empty: no limits.
  Eigen::VectorXd torque_limit;

  bool IsValid(std::string* why) const;
};

template <class Model>
class PdId : public Controller<Model> {
 public:
  using typename Controller<Model>::State;
  using typename Controller<Model>::Joints;

  // Throws std::invalid_argument when options are invalid.
  PdId(const Model& nominal, const PdIdOptions& options,
       std::shared_ptr<const AccelerationCorrection<Model>> inverse = nullptr)
      : nominal_(nominal), options_(options), inverse_(std::move(inverse)) {
    this->set_name(inverse_ ? "gp_id" : "pd_id");
    std::string why;
    if (!options.IsValid(&why) || !IsValidTorqueLimit(options.torque_limit, Model::kNq, &why)) {
      throw std::invalid_argument("PdIdOptions: " + why);
    }
    limit_ = TorqueLimitOrInfinity<Model::kNq>(options.torque_limit);
    kp_ = options.natural_frequency * options.natural_frequency;
    kd_ = 2.0 * options.damping_ratio * options.natural_frequency;
  }

  int horizon() const override { return 0; }
  void Reset() override { has_previous_ = false; }

  // The commanded acceleration v for state x and reference sample r.
  Joints Acceleration(const State& x, const ReferenceSample<Model>& r) const {
    const auto q = x.template head<Model::kNq>();
    const auto dq = x.template tail<Model::kNq>();
    return kp_ * (r.q - q) + kd_ * (r.dq - dq) + r.ddq;
  }

  StepSummary Step(const State& x, const ReferencePreview<Model>& preview,
                   Joints* tau) override {
    StepSummary s;
    const Joints q = x.template head<Model::kNq>(), dq = x.template tail<Model::kNq>();
    if (!IsFiniteInput(x, preview, 1)) {
      s.status = Status::kInvalidInput;
      s.message = "non-finite state or reference";
    } else {
      Joints v = Acceleration(x, preview[0]), eta;
      if (inverse_ && !inverse_->Evaluate(x, v, &eta)) {
        s.status = Status::kModelFailure;
        s.message = "learned inverse correction failed or is not finite";
        *tau = FallbackTorque(nominal_, q, has_previous_ ? &previous_ : nullptr, limit_);
        return s;
      }
      if (inverse_) v -= eta;
      *tau = TorqueFromAcceleration<Model, double>(nominal_, q, dq, v)
                 .cwiseMax(-limit_)
                 .cwiseMin(limit_);
      if (tau->allFinite()) {
        previous_ = *tau;
        has_previous_ = true;
        return s;
      }
      s.status = Status::kModelFailure;
      s.message = "nominal inverse dynamics is not finite";
    }
    *tau = FallbackTorque(nominal_, q, has_previous_ ? &previous_ : nullptr, limit_);
    return s;
  }

 private:
  Model nominal_;
  PdIdOptions options_;
  std::shared_ptr<const AccelerationCorrection<Model>> inverse_;
  double kp_ = 0.0, kd_ = 0.0;
  Joints limit_;
  Joints previous_ = Joints::Zero();
  bool has_previous_ = false;
};

}  // namespace nmpc

#endif  // NMPC_CONTROL_PD_ID_H_
