// Why constrained GP-MPC tracks worse than constrained MPC (issue 14,
// docs/torque_limits.md): two probes on the torque-limited scenario at
// 30 % mismatch.
//
// 1. The hybrid MPC with three prediction models: the mismatched nominal
//    (`mpc`), that nominal plus the exact forward residual (the true plant's
//    one-step velocity minus the nominal's, what a perfect forward GP would
//    learn), and the true plant itself; with the limits, then without them.
// 2. `gp_mpc` trained as nmpc_compare trains it, then again with the data of
//    its own closed-loop run added (the most favourable data it can get: the
//    test run itself): the forward GPs' error along that run, and the RMSE.
//
//   build/tests/bench/nmpc_limits_probe      (prints both tables)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "nmpc/control/hybrid_mpc.h"
#include "nmpc/sim/closed_loop.h"
#include "nmpc/sim/gp_training.h"
#include "nmpc/sim/scenario_file.h"

namespace {

using nmpc::TwoLinkArm;
using State = Eigen::Vector4d;
using Joints = Eigen::Vector2d;

// eta(x, tau) = plant(x, tau)_dq - nominal(x, tau)_dq, one period each.
class ExactForwardResidual : public nmpc::VelocityCorrection<TwoLinkArm> {
 public:
  ExactForwardResidual(const TwoLinkArm& plant, const nmpc::Discretization& plant_d,
                       const TwoLinkArm& nominal, const nmpc::Discretization& nominal_d)
      : plant_(plant), nominal_(nominal), plant_d_(plant_d), nominal_d_(nominal_d) {}
  bool Evaluate(const State& x, const Joints& tau, Joints* eta, Jacobian*) const override {
    State a, b;
    if (!nmpc::Discretize(plant_, plant_d_, x.data(), tau.data(), a.data()) ||
        !nmpc::Discretize(nominal_, nominal_d_, x.data(), tau.data(), b.data())) {
      return false;
    }
    *eta = a.tail<2>() - b.tail<2>();
    return eta->allFinite();
  }

 private:
  TwoLinkArm plant_, nominal_;
  nmpc::Discretization plant_d_, nominal_d_;
};

// The forward and inverse training rows of a closed-loop run, built as the
// excitation run builds its own (gp_training.h).
nmpc::ArmTrainingData RowsOf(const nmpc::ClosedLoopResult<TwoLinkArm>& run,
                             const TwoLinkArm& plant, const TwoLinkArm& nominal,
                             const nmpc::ExcitationOptions& e) {
  const nmpc::Discretization plant_d{e.dt, e.plant_substeps, nmpc::IntegrationMethod::kRk4};
  const nmpc::Discretization model_d{e.dt, e.prediction_substeps, e.prediction_method};
  const int n = static_cast<int>(run.steps.size());
  nmpc::ArmTrainingData d;
  d.forward_inputs.resize(n, 6);
  d.inverse_inputs.resize(n, 6);
  d.forward_targets.resize(n, 2);
  d.inverse_targets.resize(n, 2);
  for (int k = 0; k < n; ++k) {
    const State& x = run.steps[k].x;
    const Joints& tau = run.steps[k].tau;
    State next, predicted;
    Joints v;
    nmpc::Discretize(plant, plant_d, x.data(), tau.data(), next.data());
    nmpc::Discretize(nominal, model_d, x.data(), tau.data(), predicted.data());
    nmpc::AccelerationFromTorque(nominal, Joints(x.head<2>()), Joints(x.tail<2>()), tau, &v);
    const Joints reached = (next.tail<2>() - x.tail<2>()) / e.dt;
    d.forward_inputs.row(k) << x.transpose(), tau.transpose();
    d.inverse_inputs.row(k) << x.transpose(), reached.transpose();
    d.forward_targets.row(k) = (next.tail<2>() - predicted.tail<2>()).transpose();
    d.inverse_targets.row(k) = (reached - v).transpose();
  }
  return d;
}

Eigen::MatrixXd Stack(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  Eigen::MatrixXd s(a.rows() + b.rows(), a.cols());
  s << a, b;
  return s;
}

// RMS of the forward GPs' error on the rows, relative to the rows' RMS.
Joints RelativeForwardError(const nmpc::ArmGpModels& gps, const nmpc::ArmTrainingData& d) {
  Joints out;
  for (int j = 0; j < 2; ++j) {
    double err = 0.0, size = 0.0;
    for (int k = 0; k < d.forward_inputs.rows(); ++k) {
      const double m = gps.forward[j].Mean(d.forward_inputs.row(k).transpose());
      err += std::pow(m - d.forward_targets(k, j), 2);
      size += std::pow(d.forward_targets(k, j), 2);
    }
    out[j] = std::sqrt(err / size);
  }
  return out;
}

}  // namespace

int main() {
  nmpc::ArmScenario s = nmpc::BuiltInArmScenario("torque_limited");
  const double delta = 0.3;
  const TwoLinkArm plant(s.plant), nominal(nmpc::UniformTrial(s.plant, delta).nominal);
  const nmpc::Discretization plant_d{s.loop.dt, s.loop.plant_substeps,
                                     nmpc::IntegrationMethod::kRk4};

  std::printf("torque-limited scenario (|tau| <= 25, 7 N m), mismatch %.0f %%\n\n", 100 * delta);
  std::printf("1. the hybrid MPC's prediction model\n\n");
  std::printf("| limits | horizon | model | rmse_q1 | rmse_q2 | max abs e1 (after 2 s) |\n"
              "|---|---|---|---|---|---|\n");
  struct Case {
    bool limited;
    int horizon;
  };
  const char* names[3] = {"nominal (mpc)", "nominal + exact forward residual", "the true plant"};
  Eigen::MatrixXd q1 = Eigen::MatrixXd::Zero(1000, 4);  // t, q1_ref, q1 (nominal, plant)
  for (const Case& c : {Case{true, 10}, Case{false, 10}, Case{true, 20}, Case{true, 40}}) {
    nmpc::HybridMpcOptions o = s.controllers.mpc;
    o.horizon = c.horizon;
    nmpc::ClosedLoopOptions<TwoLinkArm> lo = s.loop;
    if (!c.limited) {
      o.torque_limit.resize(0);
      lo.torque_limit.setConstant(INFINITY);
    }
    nmpc::ClosedLoop<TwoLinkArm> loop(plant, s.reference, lo);
    auto exact = std::make_shared<ExactForwardResidual>(plant, plant_d, nominal, o.discretization);
    nmpc::HybridMpc<TwoLinkArm> on_nominal(nominal, o), on_corrected(nominal, o, exact),
        on_plant(plant, o);
    nmpc::HybridMpc<TwoLinkArm>* mpcs[3] = {&on_nominal, &on_corrected, &on_plant};
    for (int i = 0; i < 3; ++i) {
      const auto& r = loop.Run(mpcs[i]);
      double late = 0.0;  // past the start's transient
      for (size_t k = 0; k < r.steps.size(); ++k) {
        const auto& step = r.steps[k];
        if (step.t >= 2.0) late = std::max(late, std::abs(step.x[0] - step.ref.q[0]));
        if (c.limited && c.horizon == 10 && i != 1 && k < 1000) {
          q1(k, 0) = step.t;
          q1(k, 1) = step.ref.q[0];
          q1(k, i == 0 ? 2 : 3) = step.x[0];
        }
      }
      std::printf("| %s | %d | %s | %.4f | %.4f | %.3f rad |\n", c.limited ? "yes" : "no",
                  c.horizon, names[i], r.rmse[0], r.rmse[1], late);
    }
  }
  std::printf("\nq1 (rad) with the limits, horizon 10\n\n| t (s) | q1_ref | on the nominal | "
              "on the true plant |\n|---|---|---|---|\n");
  for (int k = 0; k <= 400 && k < 1000; k += 25) {
    std::printf("| %.2f | %.3f | %.3f | %.3f |\n", q1(k, 0), q1(k, 1), q1(k, 2), q1(k, 3));
  }

  std::printf("\n2. gp_mpc's training data (with the limits)\n\n");
  std::printf("| data | points | forward GP error along gp_mpc's run (q1, q2) | rmse_q1 | "
              "rmse_q2 |\n|---|---|---|---|---|\n");
  nmpc::ClosedLoop<TwoLinkArm> loop(plant, s.reference, s.loop);
  nmpc::ArmTrainingData data = nmpc::CollectArmTrainingData(plant, nominal, s.excitation);
  for (const char* what : {"excitation run", "+ gp_mpc's own run"}) {
    const nmpc::ArmGpModels gps = nmpc::TrainArmGps(data, s.gp);
    auto c = nmpc::MakeArmController("gp_mpc", nominal, &gps, s.controllers);
    const nmpc::ClosedLoopResult<TwoLinkArm> run = loop.Run(c.get());
    const nmpc::ArmTrainingData rows = RowsOf(run, plant, nominal, s.excitation);
    const Joints e = RelativeForwardError(gps, rows);
    std::printf("| %s | %d | %.2g, %.2g | %.4f | %.4f |\n", what,
                static_cast<int>(data.forward_inputs.rows()), e[0], e[1], run.rmse[0],
                run.rmse[1]);
    data.forward_inputs = Stack(data.forward_inputs, rows.forward_inputs);
    data.inverse_inputs = Stack(data.inverse_inputs, rows.inverse_inputs);
    data.forward_targets = Stack(data.forward_targets, rows.forward_targets);
    data.inverse_targets = Stack(data.inverse_targets, rows.inverse_targets);
  }
  return 0;
}
