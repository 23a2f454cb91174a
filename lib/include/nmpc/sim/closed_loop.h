// Closed-loop simulation: the true plant against a controller that knows only
// its nominal model (SCENARIO.md "Timing and integration").
//
// At t_k = k dt, k = 0 .. steps-1: the controller receives the measured x_k
// and the reference preview at t_k + j dt (j = 0 .. horizon), returns tau_k,
// which is held while the plant advances by RK4 with `plant_substeps`
// substeps. Each step is the controller's real-time split, Prepare(preview)
// then Feedback(x_k, preview) (controller.h): the control time is the
// wall-clock time of both, the feedback time that of Feedback() alone.
//
//   nmpc::ClosedLoop<nmpc::TwoLinkArm> loop(plant, reference, {});
//   const nmpc::ClosedLoopResult<nmpc::TwoLinkArm>& run = loop.Run(&controller);
//
// Buffers are sized in the constructor and at the start of Run(); the loop
// itself does not allocate.
#ifndef NMPC_SIM_CLOSED_LOOP_H_
#define NMPC_SIM_CLOSED_LOOP_H_

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "nmpc/control/controller.h"
#include "nmpc/model/integrator.h"
#include "nmpc/sim/metrics.h"
#include "nmpc/sim/reference.h"

namespace nmpc {

template <class Model>
struct ClosedLoopOptions {
  using State = Eigen::Matrix<double, Model::kNx, 1>;
  double dt = 0.01;        // s, control period
  int steps = 1000;        // N (10 s)
  int plant_substeps = 10; // RK4 substeps of the true plant per period (1 ms)
  State x0 = State::Zero();
  // The plant saturates the torque at |tau_i| <= torque_limit[i] N m.
  JointVector<Model, double> torque_limit = JointVector<Model, double>::Constant(INFINITY);

  bool IsValid(std::string* why) const {
    Discretization d{dt, plant_substeps, IntegrationMethod::kRk4};
    if (!d.IsValid(why)) return false;
    if (steps < 1) {
      if (why) *why = "steps = " + std::to_string(steps) + " must be >= 1";
      return false;
    }
    if (!(torque_limit.array() > 0.0).all()) {
      if (why) *why = "torque_limit must be > 0 (+inf: none)";
      return false;
    }
    if (!x0.allFinite()) {
      if (why) *why = "x0 must be finite";
      return false;
    }
    return true;
  }
};

template <class Model>
struct StepRecord {
  double t = 0.0;
  Eigen::Matrix<double, Model::kNx, 1> x;  // measured state at t
  ReferenceSample<Model> ref;              // reference at t
  JointVector<Model, double> tau;          // torque held over [t, t + dt)
  StepSummary summary;
  double control_ms = 0.0;   // Prepare + Feedback
  double feedback_ms = 0.0;  // Feedback alone
};

template <class Model>
struct ClosedLoopResult {
  std::vector<StepRecord<Model>> steps;
  JointVector<Model, double> rmse = JointVector<Model, double>::Zero();
  JointVector<Model, double> max_abs_tau = JointVector<Model, double>::Zero();
  TimingStats control_ms;
  TimingStats feedback_ms;
  // StepSummary's counts, averaged over the steps.
  double linearizations_mean = 0.0, qp_iterations_mean = 0.0, ipopt_iterations_mean = 0.0;
  int failures = 0;          // steps whose status IsFailure()
  bool plant_diverged = false;  // the plant state became non-finite; run cut short
};

template <class Model>
class ClosedLoop {
 public:
  using State = Eigen::Matrix<double, Model::kNx, 1>;
  using Joints = JointVector<Model, double>;

  ClosedLoop(const Model& plant, const SumOfSinesReference<Model>& reference,
             const ClosedLoopOptions<Model>& options)
      : plant_(plant), reference_(reference), options_(options) {
    std::string why;
    if (!options.IsValid(&why)) throw std::invalid_argument("ClosedLoopOptions: " + why);
    result_.steps.resize(options.steps);
    times_.reserve(options.steps);
  }

  const ClosedLoopResult<Model>& Run(Controller<Model>* controller) {
    const Discretization plant_d{options_.dt, options_.plant_substeps, IntegrationMethod::kRk4};
    preview_.resize(controller->horizon() + 1);
    controller->Reset();
    ClosedLoopResult<Model>& out = result_;
    out.steps.resize(options_.steps);  // within capacity: no allocation
    out.failures = 0;
    out.plant_diverged = false;
    out.max_abs_tau.setZero();
    Joints sq_err = Joints::Zero();
    double linearizations = 0.0, qp_iterations = 0.0, ipopt_iterations = 0.0;
    State x = options_.x0, next;
    int n = 0;
    for (int k = 0; k < options_.steps; ++k, ++n) {
      const double t = k * options_.dt;
      for (size_t j = 0; j < preview_.size(); ++j) {
        preview_[j] = reference_.Sample(t + static_cast<double>(j) * options_.dt);
      }
      StepRecord<Model>& rec = out.steps[k];
      rec.t = t;
      rec.x = x;
      rec.ref = preview_[0];
      const auto start = std::chrono::steady_clock::now();
      controller->Prepare(preview_);
      const auto measured = std::chrono::steady_clock::now();
      rec.summary = controller->Feedback(x, preview_, &rec.tau);
      const auto stop = std::chrono::steady_clock::now();
      rec.control_ms = std::chrono::duration<double, std::milli>(stop - start).count();
      rec.feedback_ms = std::chrono::duration<double, std::milli>(stop - measured).count();
      const Joints e = rec.ref.q - x.template head<Model::kNq>();
      sq_err += e.cwiseAbs2();
      out.max_abs_tau = out.max_abs_tau.cwiseMax(rec.tau.cwiseAbs());
      linearizations += rec.summary.linearizations;
      qp_iterations += rec.summary.qp_iterations;
      ipopt_iterations += rec.summary.ipopt_iterations;
      if (IsFailure(rec.summary.status)) ++out.failures;
      const Joints applied =
          rec.tau.cwiseMax(-options_.torque_limit).cwiseMin(options_.torque_limit);
      if (!Discretize(plant_, plant_d, x.data(), applied.data(), next.data()) ||
          !next.allFinite()) {
        out.plant_diverged = true;
        ++n;
        break;
      }
      x = next;
    }
    out.steps.resize(n);  // shrinks only: no allocation
    times_.clear();
    for (const StepRecord<Model>& r : out.steps) times_.push_back(r.control_ms);
    out.control_ms = ComputeTimingStats(times_);
    times_.clear();
    for (const StepRecord<Model>& r : out.steps) times_.push_back(r.feedback_ms);
    out.feedback_ms = ComputeTimingStats(times_);
    out.rmse = (sq_err / static_cast<double>(n)).cwiseSqrt();
    out.linearizations_mean = linearizations / n;
    out.qp_iterations_mean = qp_iterations / n;
    out.ipopt_iterations_mean = ipopt_iterations / n;
    return out;
  }

 private:
  Model plant_;
  SumOfSinesReference<Model> reference_;
  ClosedLoopOptions<Model> options_;
  ReferencePreview<Model> preview_;
  ClosedLoopResult<Model> result_;
  std::vector<double> times_;
};

}  // namespace nmpc

#endif  // NMPC_SIM_CLOSED_LOOP_H_
