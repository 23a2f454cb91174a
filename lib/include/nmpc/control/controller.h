// The interface every controller of a manipulator model implements.
//
// Per control step k the caller gives the measured state x_k = (q, dq) and a
// reference preview: preview[j] = (q_ref, dq_ref, ddq_ref) at t_k + j dt for
// j = 0 .. horizon() (so horizon() + 1 samples; 1 for a controller without a
// horizon). The controller returns the torque to hold over [t_k, t_k + dt)
// and a StepSummary. Controllers keep their own integral state zeta (the sum
// of the position errors e_0 .. e_{k-1}) and warm start; Reset() clears both.
//
//   std::vector<nmpc::ReferenceSample<TwoLinkArm>> preview(c.horizon() + 1);
//   ... fill preview ...
//   Eigen::Vector2d tau;
//   const auto summary = c.Step(x, preview, &tau);   // never throws
//
//   c.Prepare(preview);                 // or split: before x_k arrives,
//   c.Feedback(x, preview, &tau);       // then as soon as it does
#ifndef NMPC_CONTROL_CONTROLLER_H_
#define NMPC_CONTROL_CONTROLLER_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "nmpc/common/status.h"
#include "nmpc/model/manipulator.h"

namespace nmpc {

template <class Model>
struct ReferenceSample {
  JointVector<Model, double> q, dq, ddq;
};

template <class Model>
using ReferencePreview = std::vector<ReferenceSample<Model>>;

struct StepSummary {
  Status status = Status::kSuccess;
  // What the step iterated, each counted on its own (0 where it does not
  // apply): model linearisations (Gauss-Newton / SQP iterations; 1 for a
  // real-time iteration), iterations of a QP solver (the box QP, the
  // interior point), Ipopt's iterations.
  int linearizations = 0;
  int qp_iterations = 0;
  int ipopt_iterations = 0;
  int evaluations = 0;           // predictions over the horizon, with or without Jacobians
  double cost = 0.0;             // predicted cost of the returned plan, if any
  const char* message = "";      // static text, empty on success
};

template <class Model>
class Controller {
 public:
  static constexpr int kNq = Model::kNq;
  using State = Eigen::Matrix<double, Model::kNx, 1>;
  using Joints = JointVector<Model, double>;

  virtual ~Controller() = default;
  // "pd_id", "gp_nmpc", ...: set by the controller, changeable (e.g. a suffix).
  const std::string& name() const { return name_; }
  void set_name(std::string name) { name_ = std::move(name); }
  // Intervals of reference preview needed after t_k.
  virtual int horizon() const = 0;
  virtual void Reset() = 0;
  // `preview` must hold at least horizon() + 1 samples.
  virtual StepSummary Step(const State& x, const ReferencePreview<Model>& preview,
                           Joints* tau) = 0;

  // The real-time split of a step. Prepare() does what needs only the preview
  // of the coming step (it may run while x_k is being measured); Feedback()
  // the rest, given x_k and the same preview. Prepare then Feedback returns
  // what Step returns, bit for bit. Controllers without a split prepare
  // nothing and do the whole step in Feedback.
  virtual void Prepare(const ReferencePreview<Model>& preview) { (void)preview; }
  virtual StepSummary Feedback(const State& x, const ReferencePreview<Model>& preview,
                               Joints* tau) {
    return Step(x, preview, tau);
  }

 private:
  std::string name_;
};

// True when x and the first `samples` entries of the preview are finite.
template <class Model>
bool IsFiniteInput(const Eigen::Matrix<double, Model::kNx, 1>& x,
                   const ReferencePreview<Model>& preview, int samples) {
  if (!x.allFinite() || static_cast<int>(preview.size()) < samples) return false;
  for (int j = 0; j < samples; ++j) {
    const ReferenceSample<Model>& r = preview[j];
    if (!r.q.allFinite() || !r.dq.allFinite() || !r.ddq.allFinite()) return false;
  }
  return true;
}

// Shifts a plan of kNq-sized blocks by one interval, its last block repeated:
// the warm start of the predictive controllers.
template <int kNq>
void ShiftPlan(Eigen::VectorXd* plan) {
  const int p = static_cast<int>(plan->size()) / kNq;
  for (int j = 0; j + 1 < p; ++j) {
    plan->template segment<kNq>(j * kNq) = plan->template segment<kNq>((j + 1) * kNq);
  }
}

// zeta += q_ref - q when both are finite (the integral state is kept up to
// date also on a failed step).
template <class Model>
void AccumulateError(const Eigen::Matrix<double, Model::kNx, 1>& x,
                     const ReferencePreview<Model>& preview, JointVector<Model, double>* zeta) {
  const JointVector<Model, double> q = x.template head<Model::kNq>();
  if (q.allFinite() && !preview.empty() && preview[0].q.allFinite()) *zeta += preview[0].q - q;
}

}  // namespace nmpc

#endif  // NMPC_CONTROL_CONTROLLER_H_
