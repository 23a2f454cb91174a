// The two-link arm (nmpc::TwoLinkArm, the paper's Table I) moving its end
// effector to a Cartesian target, with the general optimal-control layer.
//
// q1 from the horizontal, q2 relative to link 1, links 0.4 m. From hanging
// straight down at rest, put the end effector at (0.5, 0.3) m and hold it
// there: a cost on the end-effector position (forward kinematics below,
// templated like the rest), small stage costs on the joint rates and on the
// torque beyond the model's gravity compensation, |tau| <= 25 N m, and an
// elbow limit q2 <= 1.8 rad as a state bound (the fastest way there swings
// the elbow to 2.4 rad; the target itself needs 1.51). The plant's links are
// 10 % heavier than the model's, and the controller is the converged SQP
// and its real-time iteration, at 50 Hz.
//
// Run: build/examples/arm_end_effector   (exit status 0 when the end
// effector ends within 5 mm of the target in every run, the elbow limit
// binds in the plan and holds in closed loop, and the torques stay bounded)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "nmpc/check/ocp_jacobian_check.h"
#include "nmpc/model/two_link_arm.h"
#include "nmpc/ocp/sqp_solver.h"
#include "nmpc/sim/ocp_closed_loop.h"

constexpr double kTargetX = 0.5, kTargetY = 0.3;  // m
constexpr double kElbowLimit = 1.8;                // rad, q2 <= this
constexpr double kBackOff = 0.01;                  // rad, kept off it in the plan
constexpr double kTorqueLimit = 25.0;              // N m, each joint

// End-effector position of joint angles q (link lengths of the model).
template <typename T>
void EndEffector(const T* q, T* p) {
  using std::cos;
  using std::sin;
  p[0] = 0.4 * cos(q[0]) + 0.4 * cos(q[0] + q[1]);
  p[1] = 0.4 * sin(q[0]) + 0.4 * sin(q[0] + q[1]);
}

struct ArmReach {
  static constexpr int kNx = 4, kNu = 2, kNr = 6, kNrN = 4;
  nmpc::DiscreteModel<nmpc::TwoLinkArm> model{nmpc::TwoLinkArm{},
                                              {0.02, 1, nmpc::IntegrationMethod::kRk4}};
  double dt() const { return model.discretization.dt; }

  template <typename T>
  bool Dynamics(const T* x, const T* u, const double*, T* x_next) const {
    return model(x, u, x_next);
  }
  template <typename T>
  bool Residual(const T* x, const T* u, const double*, T* r) const {
    const Eigen::Matrix<T, 2, 1> g = model.model.Gravity(Eigen::Matrix<T, 2, 1>(x[0], x[1]));
    r[0] = 0.1 * x[2];
    r[1] = 0.1 * x[3];
    r[2] = 0.05 * (u[0] - g[0]);
    r[3] = 0.05 * (u[1] - g[1]);
    // The end effector on the way too: without it the receding horizon
    // creeps in (7 mm short after 2 s, nominal plant), and the offset the
    // heavier links leave (no integral action) is 1 / this weight (14 mm
    // at 10, 5 mm at 30, 2 mm at 100, measured).
    T p[2];
    EndEffector(x, p);
    r[4] = 50.0 * (p[0] - kTargetX);
    r[5] = 50.0 * (p[1] - kTargetY);
    return true;
  }
  template <typename T>
  bool TerminalResidual(const T* x, const double*, T* r) const {
    T p[2];
    EndEffector(x, p);
    r[0] = 100.0 * (p[0] - kTargetX);
    r[1] = 100.0 * (p[1] - kTargetY);
    r[2] = 1.0 * x[2];
    r[3] = 1.0 * x[3];
    return true;
  }
};

int main() {
  // Every Jacobian the solvers use (the arm's RK4, the end-effector
  // residuals) against central differences, at states across the reach.
  double jacobian_error = 0.0;
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector4d x(-1.5 + 0.3 * i, std::sin(i), std::cos(2.0 * i), -0.5 * i);
    const Eigen::Vector2d u(20.0 * std::sin(i), 5.0 * std::cos(i));
    for (const auto& e : nmpc::CheckOcpJacobians(ArmReach{}, x, u, {})) {
      jacobian_error = std::max(jacobian_error, e.cmp.max_rel_err);
    }
  }
  std::printf("Jacobians against central differences: max rel err %.1e\n", jacobian_error);
  if (!(jacobian_error <= 1e-6)) return 1;
  const Eigen::Vector4d x0(-M_PI / 2, 0.0, 0.0, 0.0);  // hanging down, at rest
  nmpc::OcpConstraints<ArmReach> constraints;
  constraints.BoundInput(0, -kTorqueLimit, kTorqueLimit);
  constraints.BoundInput(1, -kTorqueLimit, kTorqueLimit);
  // Backed off by 0.01 rad: the heavier plant overshoots the plan's elbow
  // angle by up to 4 mrad (measured without the back-off). Soft: hard, the
  // heavier elbow rising at 0.26 s reaches states from which the model
  // cannot stop before the bound, the QP is infeasible and the step fails.
  constraints.BoundState(1, -INFINITY, kElbowLimit).BackOff(kBackOff).Soft(1e3, 1e3);
  nmpc::SqpOptions options;
  options.horizon = 40;  // 0.8 s

  // The plan from the start, with and without the elbow limit.
  nmpc::SqpSolver<ArmReach> plan(ArmReach{}, constraints, options);
  const nmpc::OcpSummary s = plan.Solve(x0);
  nmpc::OcpConstraints<ArmReach> free = constraints;
  free.BoundState(1, -INFINITY, INFINITY);
  nmpc::SqpSolver<ArmReach> plan_free(ArmReach{}, free, options);
  plan_free.Solve(x0);
  double q2_plan = -INFINITY, q2_free = -INFINITY;
  for (int k = 0; k <= options.horizon; ++k) {
    q2_plan = std::max(q2_plan, plan.state(k)[1]);
    q2_free = std::max(q2_free, plan_free.state(k)[1]);
  }
  std::printf("plan: %s; max q2 %.4f rad (%.4f without the limit)\n", s.BriefReport().c_str(),
              q2_plan, q2_free);
  bool ok = s.status == nmpc::Status::kConverged && q2_plan >= kElbowLimit - kBackOff - 1e-6 && q2_plan <= kElbowLimit &&
            q2_free > kElbowLimit + 0.1;
  if (!ok) std::printf("  FAILED: the elbow limit does not bind in the plan\n");

  nmpc::TwoLinkArmParameters heavy = nmpc::TwoLinkArmParameters().Scaled(0.1);
  heavy.l1 = heavy.l2 = 0.4;  // geometry known: only the mass properties are off
  const auto plant =
      nmpc::PlantFromModel(nmpc::TwoLinkArm(heavy), {0.02, 10, nmpc::IntegrationMethod::kRk4});
  nmpc::OcpLoopOptions loop;
  loop.dt = 0.02;
  loop.steps = 150;  // 3 s

  std::printf("%-5s %8s %10s %10s %10s %10s %9s\n", "run", "error_mm", "max_q2", "max|tau|",
              "median_ms", "max_ms", "failures");
  for (const bool rti : {false, true}) {
    nmpc::SqpOptions o = options;
    o.real_time_iteration = rti;
    nmpc::SqpSolver<ArmReach> mpc(ArmReach{}, constraints, o);
    if (rti) {  // one QP a step: start from the converged plan
      std::vector<Eigen::Vector4d> xs;
      std::vector<Eigen::Vector2d> us;
      for (int k = 0; k <= o.horizon; ++k) xs.push_back(plan.state(k));
      for (int k = 0; k < o.horizon; ++k) us.push_back(plan.input(k));
      mpc.SetInitialGuess(xs, us);
    }
    const auto run = nmpc::SimulateOcpLoop(&mpc, plant, nmpc::NoParameters(), x0, loop);
    double max_q2 = -INFINITY, max_tau = 0.0, p[2];
    for (const auto& step : run.steps) {
      max_q2 = std::max(max_q2, step.x[1]);
      max_tau = std::max(max_tau, step.u.lpNorm<Eigen::Infinity>());
    }
    max_q2 = std::max(max_q2, run.final_state[1]);
    EndEffector(run.final_state.data(), p);
    const double error = std::hypot(p[0] - kTargetX, p[1] - kTargetY);
    std::printf("%-5s %8.3f %10.4f %10.3f %10.3f %10.3f %9d\n", rti ? "rti" : "sqp", 1e3 * error,
                max_q2, max_tau, run.control_ms.median, run.control_ms.max, run.failures);
    const bool pass = error <= 5e-3 && max_q2 <= kElbowLimit &&
                      max_tau <= kTorqueLimit + 1e-9 && run.failures == 0 && !run.plant_failed;
    if (!pass) std::printf("  FAILED: %s\n", rti ? "rti" : "sqp");
    ok = ok && pass;
  }
  return ok ? 0 : 1;
}
