// The Franka Panda read from its URDF (urdf/panda.urdf) moving its flange to
// a Cartesian target with the general optimal-control layer, under the
// joint limits the file gives: positions, velocities (2.175 and 2.61 rad/s)
// and torques (87 and 12 N m), all as bounds of the problem, from
// nmpc::BoundJointLimits.
//
// From the classic pose at rest, move the flange 0.2 m forward, 0.2 m to the
// side and 0.1 m down and hold it there: a cost on the flange position (the model's
// TipPose, templated like the rest), small ones on the joint rates, on the
// torque beyond gravity and on the distance from the classic pose (the arm
// has four joints more than a position needs). The fastest way there drives
// a joint past its velocity limit (the plan without the velocity rows shows
// it: 2.3 times the limit), so that limit binds. The controller is the converged SQP and its
// real-time iteration at 50 Hz, horizon 0.5 s; the plant is the same model
// integrated with 10 RK4 steps a period.
//
// Run: build/examples/panda_reach [path/to/panda.urdf]   (exit status 0 when
// the flange ends within 5 mm of the target in every run, a velocity limit
// binds in the plan, and no position, velocity or torque limit is passed in
// closed loop)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <optional>
#include <string>
#include <vector>

#include "nmpc/check/ocp_jacobian_check.h"
#include "nmpc/ocp/sqp_solver.h"
#include "nmpc/sim/ocp_closed_loop.h"
#include "nmpc/urdf/urdf_chain.h"

using Panda = nmpc::SerialChain<7>;
using State = Eigen::Matrix<double, 14, 1>;
using Input = Eigen::Matrix<double, 7, 1>;

const Input kClassic = (Input() << 0, -M_PI / 4, 0, -3 * M_PI / 4, 0, M_PI / 2, M_PI / 4).finished();
constexpr double kBackOff = 0.05;  // rad/s kept off the velocity limits in the plan

struct PandaReach {
  static constexpr int kNx = 14, kNu = 7, kNr = 3 + 7 + 7 + 7, kNrN = 3 + 7;
  nmpc::DiscreteModel<Panda> model;
  Eigen::Vector3d target;

  template <typename T>
  bool Dynamics(const T* x, const T* u, const double*, T* x_next) const {
    return model(x, u, x_next);
  }
  template <typename T>
  Eigen::Matrix<T, 3, 1> Flange(const T* x) const {
    Eigen::Matrix<T, 3, 3> rotation;
    Eigen::Matrix<T, 3, 1> position;
    const Eigen::Matrix<T, 7, 1> q = Eigen::Map<const Eigen::Matrix<T, 7, 1>>(x);
    model.model.TipPose(q, &rotation, &position);
    return position;
  }
  template <typename T>
  bool Residual(const T* x, const T* u, const double*, T* r) const {
    const Eigen::Matrix<T, 7, 1> q = Eigen::Map<const Eigen::Matrix<T, 7, 1>>(x);
    const Eigen::Matrix<T, 7, 1> g = model.model.Gravity(q);
    const Eigen::Matrix<T, 3, 1> p = Flange(x);
    for (int i = 0; i < 3; ++i) r[i] = 30.0 * (p[i] - target[i]);
    for (int i = 0; i < 7; ++i) {
      r[3 + i] = 0.1 * x[7 + i];
      r[10 + i] = 0.02 * (u[i] - g[i]);
      r[17 + i] = 0.3 * (x[i] - kClassic[i]);
    }
    return true;
  }
  template <typename T>
  bool TerminalResidual(const T* x, const double*, T* r) const {
    const Eigen::Matrix<T, 3, 1> p = Flange(x);
    for (int i = 0; i < 3; ++i) r[i] = 100.0 * (p[i] - target[i]);
    for (int i = 0; i < 7; ++i) r[3 + i] = 1.0 * x[7 + i];
    return true;
  }
};

int main(int argc, char** argv) {
  const std::string urdf = argc > 1 ? argv[1] : NMPC_PANDA_URDF;
  nmpc::UrdfChainOptions options;
  options.base = "panda_link0";
  options.tip = "panda_link8";
  options.armature = {0.6057, 0.6057, 0.4625, 0.4625, 0.2055, 0.2055, 0.2055};
  // A file that does not load (or is not a 7-joint chain to the flange):
  // its message, naming the file and the element, and status 2.
  std::optional<Panda> loaded;
  try {
    loaded.emplace(nmpc::LoadUrdfChain<7>(urdf, options));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "panda_reach: %s\n", e.what());
    return 2;
  }
  const Panda& panda = *loaded;
  const nmpc::Discretization d{0.02, 1, nmpc::IntegrationMethod::kRk4};

  State x0;
  x0 << kClassic, Input::Zero();
  PandaReach problem{{panda, d}, Eigen::Vector3d::Zero()};
  problem.target = problem.Flange(x0.data()) + Eigen::Vector3d(0.2, 0.2, -0.1);
  // Every Jacobian the solvers use (the chain's RK4, the flange residuals)
  // against central differences, at states around the classic pose.
  double jacobian_error = 0.0;
  for (int i = 0; i < 5; ++i) {
    State x;
    Input u;
    for (int j = 0; j < 7; ++j) {
      x[j] = kClassic[j] + 0.3 * std::sin(i + 2.0 * j);
      x[7 + j] = std::cos(3.0 * i + j);
      u[j] = 5.0 * std::sin(i - j);
    }
    for (const auto& e : nmpc::CheckOcpJacobians(problem, x, u, {})) {
      jacobian_error = std::max(jacobian_error, e.cmp.max_rel_err);
    }
  }
  std::printf("Jacobians against central differences: max rel err %.1e\n", jacobian_error);
  if (!(jacobian_error <= 1e-6)) return 1;

  // Every limit of the file as a bound; the velocity rows backed off (the
  // plant, integrated more finely, runs a little ahead of the plan) and soft
  // (so that a state from which the model cannot keep them still has a plan).
  nmpc::OcpConstraints<PandaReach> constraints;
  nmpc::BoundJointLimits(panda, &constraints);
  for (int i = 0; i < 7; ++i) {
    const double v = panda.velocity_limit()[i];
    constraints.BoundState(7 + i, -v, v).BackOff(kBackOff).Soft(1e3, 1e3);
  }
  nmpc::SqpOptions sqp;
  sqp.horizon = 25;  // 0.5 s

  // The plan from the start, with and without the velocity rows.
  nmpc::SqpSolver<PandaReach> plan(problem, constraints, sqp);
  const nmpc::OcpSummary s = plan.Solve(x0);
  nmpc::OcpConstraints<PandaReach> free = constraints;
  for (int i = 0; i < 7; ++i) free.BoundState(7 + i, -INFINITY, INFINITY);
  nmpc::SqpSolver<PandaReach> plan_free(problem, free, sqp);
  plan_free.Solve(x0);
  // The largest joint rate as a fraction of its limit, in each plan.
  double speed = 0.0, speed_free = 0.0;
  for (int k = 0; k <= sqp.horizon; ++k) {
    for (int i = 0; i < 7; ++i) {
      const double v = panda.velocity_limit()[i] - kBackOff;
      speed = std::max(speed, std::abs(plan.state(k)[7 + i]) / v);
      speed_free = std::max(speed_free, std::abs(plan_free.state(k)[7 + i]) / v);
    }
  }
  std::printf("plan: %s; fastest joint at %.4f of its backed-off limit (%.3f without the "
              "velocity rows)\n", s.BriefReport().c_str(), speed, speed_free);
  bool ok = s.status == nmpc::Status::kConverged && speed > 1.0 - 1e-4 && speed < 1.0 + 1e-4 &&
            speed_free > 1.1;
  if (!ok) std::printf("  FAILED: the velocity limit does not bind in the plan\n");

  const auto plant = nmpc::PlantFromModel(panda, {0.02, 10, nmpc::IntegrationMethod::kRk4});
  nmpc::OcpLoopOptions loop;
  loop.dt = 0.02;
  loop.steps = 100;  // 2 s
  std::printf("%-5s %8s %12s %12s %12s %10s %10s %9s\n", "run", "error_mm", "q_margin",
              "dq/limit", "tau/limit", "median_ms", "max_ms", "failures");
  for (const bool rti : {false, true}) {
    nmpc::SqpOptions o = sqp;
    o.real_time_iteration = rti;
    nmpc::SqpSolver<PandaReach> mpc(problem, constraints, o);
    if (rti) {  // one QP a step: start from the converged plan
      std::vector<State> xs;
      std::vector<Input> us;
      for (int k = 0; k <= o.horizon; ++k) xs.push_back(plan.state(k));
      for (int k = 0; k < o.horizon; ++k) us.push_back(plan.input(k));
      mpc.SetInitialGuess(xs, us);
    }
    const auto run = nmpc::SimulateOcpLoop(&mpc, plant, nmpc::NoParameters(), x0, loop);
    // The smallest distance to a position limit (rad), the largest rate and
    // torque as fractions of their limits, over the run.
    double q_margin = INFINITY, dq_ratio = 0.0, tau_ratio = 0.0;
    std::vector<State> states;
    for (const auto& step : run.steps) states.push_back(step.x);
    states.push_back(run.final_state);
    for (const State& x : states) {
      for (int i = 0; i < 7; ++i) {
        q_margin = std::min({q_margin, x[i] - panda.lower()[i], panda.upper()[i] - x[i]});
        dq_ratio = std::max(dq_ratio, std::abs(x[7 + i]) / panda.velocity_limit()[i]);
      }
    }
    for (const auto& step : run.steps) {
      for (int i = 0; i < 7; ++i) {
        tau_ratio = std::max(tau_ratio, std::abs(step.u[i]) / panda.effort_limit()[i]);
      }
    }
    const double error = (problem.Flange(run.final_state.data()) - problem.target).norm();
    std::printf("%-5s %8.3f %12.4f %12.4f %12.4f %10.3f %10.3f %9d\n", rti ? "rti" : "sqp",
                1e3 * error, q_margin, dq_ratio, tau_ratio, run.control_ms.median,
                run.control_ms.max, run.failures);
    const bool pass = error <= 5e-3 && q_margin >= 0.0 && dq_ratio <= 1.0 &&
                      tau_ratio <= 1.0 + 1e-12 && run.failures == 0 && !run.plant_failed;
    if (!pass) std::printf("  FAILED: %s\n", rti ? "rti" : "sqp");
    ok = ok && pass;
  }
  return ok ? 0 : 1;
}
