// A unicycle driving to a goal around a circular obstacle, with the general
// optimal-control layer: one problem, solved by the Gauss-Newton SQP
// (SqpSolver) and by Ipopt (OcpIpopt) from the same start, then driven in
// closed loop by the SQP.
//
// State (x, y, heading theta), inputs (speed v, turn rate omega), RK4 with
// dt = 0.1 s. From the origin facing +x, reach (4, 0) heading 0; a disc of
// radius 0.5 m centred at (2, 0.1) lies across the straight line and is
// kept out by the path constraint h = (x - xo)^2 + (y - yo)^2 - r^2 >= 0.
// -0.5 <= v <= 1 m/s, |omega| <= 1 rad/s.
//
// Run: build/examples/unicycle_obstacle   (exit status 0 when both solvers
// converge to the same plan, the obstacle constraint is active in it, and
// the closed loop reaches the goal without touching the disc)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "nmpc/check/ocp_jacobian_check.h"
#include "nmpc/ipopt/ocp_ipopt.h"
#include "nmpc/ocp/sqp_solver.h"
#include "nmpc/sim/ocp_closed_loop.h"

struct Unicycle {
  static constexpr int kNx = 3, kNu = 2;
  template <typename T>
  bool operator()(const T* x, const T* u, T* xdot) const {
    using std::cos;
    using std::sin;
    xdot[0] = u[0] * cos(x[2]);
    xdot[1] = u[0] * sin(x[2]);
    xdot[2] = u[1];
    return true;
  }
};

// Small stage weights on the position: Gauss-Newton neglects the curvature
// the residuals' size brings in (0.5 instead of 0.2 makes both the SQP and
// Ipopt's Gauss-Newton Hessian fail to converge).
struct UnicycleObstacle {
  static constexpr int kNx = 3, kNu = 2, kNr = 4, kNrN = 3, kNh = 1;
  nmpc::DiscreteModel<Unicycle> model{Unicycle{}, {0.1, 1, nmpc::IntegrationMethod::kRk4}};
  double goal_x = 4.0, goal_y = 0.0;
  double xo = 2.0, yo = 0.1, radius = 0.5;  // the obstacle
  double dt() const { return model.discretization.dt; }

  template <typename T>
  bool Dynamics(const T* x, const T* u, const double*, T* x_next) const {
    return model(x, u, x_next);
  }
  template <typename T>
  bool Residual(const T* x, const T* u, const double*, T* r) const {
    r[0] = 0.2 * (x[0] - goal_x);
    r[1] = 0.2 * (x[1] - goal_y);
    r[2] = 0.3 * u[0];
    r[3] = 0.3 * u[1];
    return true;
  }
  template <typename T>
  bool TerminalResidual(const T* x, const double*, T* r) const {
    r[0] = 5.0 * (x[0] - goal_x);
    r[1] = 5.0 * (x[1] - goal_y);
    r[2] = 1.0 * x[2];
    return true;
  }
  template <typename T>
  bool PathConstraint(const T* x, const T*, const double*, T* h) const {
    const T dx = x[0] - xo, dy = x[1] - yo;
    h[0] = dx * dx + dy * dy - radius * radius;
    return true;
  }
  // Distance from the disc's edge (m, negative inside).
  double Clearance(const Eigen::Vector3d& x) const {
    return std::hypot(x[0] - xo, x[1] - yo) - radius;
  }
};

int main() {
  const UnicycleObstacle problem;
  // Every Jacobian the solvers use (dynamics, residuals, the obstacle row)
  // against central differences, at states around the course.
  double jacobian_error = 0.0;
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector3d x(0.4 * i, std::sin(i), 0.7 * i);
    const Eigen::Vector2d u(std::cos(i), 0.5 * std::sin(2.0 * i));
    for (const auto& e : nmpc::CheckOcpJacobians(problem, x, u, {})) {
      jacobian_error = std::max(jacobian_error, e.cmp.max_rel_err);
    }
  }
  std::printf("Jacobians against central differences: max rel err %.1e\n", jacobian_error);
  if (!(jacobian_error <= 1e-6)) return 1;
  nmpc::OcpConstraints<UnicycleObstacle> constraints;
  constraints.BoundInput(0, -0.5, 1.0);
  constraints.BoundInput(1, -1.0, 1.0);
  // h >= 0.01 m^2 on the plan: |p - o| >= sqrt(r^2 + 0.01) = r + 1 cm, for
  // the arcs between the 0.1 s samples (without it the closed loop cuts
  // 0.9 mm into the disc between two samples on it).
  constraints.BoundPath(0, 0.0, INFINITY).BackOff(0.01);
  constexpr int kN = 50;  // 5 s: the goal is reachable within the horizon
  const Eigen::Vector3d x0(0.0, 0.0, 0.0);

  nmpc::SqpOptions so;
  so.horizon = kN;
  so.max_iterations = 100;
  // Gauss-Newton converges linearly here (a factor 0.65 an iteration):
  // the default 1e-10 stops once steps are ~1e-5 with the plan 2e-6 off.
  so.cost_resolution = 1e-13;
  nmpc::SqpSolver<UnicycleObstacle> sqp(problem, constraints, so);
  const nmpc::OcpSummary s_sqp = sqp.Solve(x0);

  nmpc::OcpIpoptOptions io;
  io.horizon = kN;
  io.hessian = nmpc::OcpIpoptOptions::Hessian::kExact;
  io.ipopt.numeric_options["bound_relax_factor"] = 0.0;  // h >= 0 exactly, as the SQP
  nmpc::OcpIpopt<UnicycleObstacle> ipopt(problem, constraints, io);
  const nmpc::OcpSummary s_ip = ipopt.Solve(x0);

  // The two plans, and the smallest h along each (the constraint is active
  // where h = 0.01, the back-off).
  double dx = 0.0, du = 0.0, h_sqp = INFINITY, h_ip = INFINITY;
  for (int k = 0; k <= kN; ++k) {
    dx = std::max(dx, (sqp.state(k) - ipopt.state(k)).lpNorm<Eigen::Infinity>());
    if (k == kN) break;
    du = std::max(du, (sqp.input(k) - ipopt.input(k)).lpNorm<Eigen::Infinity>());
    double h;
    problem.PathConstraint(sqp.state(k).data(), sqp.input(k).data(), nullptr, &h);
    h_sqp = std::min(h_sqp, h);
    problem.PathConstraint(ipopt.state(k).data(), ipopt.input(k).data(), nullptr, &h);
    h_ip = std::min(h_ip, h);
  }
  std::printf("%-6s %-10s %5s %9s %14s %12s\n", "solver", "status", "iter", "time_ms", "cost",
              "min_h-0.01");
  std::printf("%-6s %-10s %5d %9.2f %14.10f %12.2e\n", "sqp", nmpc::StatusName(s_sqp.status),
              s_sqp.iterations, 1e3 * s_sqp.total_time, s_sqp.cost, h_sqp - 0.01);
  std::printf("%-6s %-10s %5d %9.2f %14.10f %12.2e\n", "ipopt", nmpc::StatusName(s_ip.status),
              s_ip.iterations, 1e3 * s_ip.total_time, s_ip.cost, h_ip - 0.01);
  std::printf("plans differ by %.2e (states), %.2e (inputs); costs by %.2e\n", dx, du,
              std::abs(s_sqp.cost - s_ip.cost));

  // Closed loops, 10 s, by the SQP, its real-time iteration (from the
  // converged plan) and Ipopt; the plant integrates the same model with 10
  // substeps a period and records the clearance at each of them.
  struct Loop {
    const char* name;
    double goal_error, clearance, median_ms, max_ms;
    int failures;
    bool plant_failed;
  };
  auto drive = [&](auto* solver, const char* name) {
    double clearance = INFINITY;
    auto plant = [&](const Eigen::Vector3d& x, const Eigen::Vector2d& u, Eigen::Vector3d* next) {
      *next = x;
      for (int i = 0; i < 10; ++i) {
        nmpc::Discretize(Unicycle{}, {0.01, 1}, next->data(), u.data(), next->data());
        clearance = std::min(clearance, problem.Clearance(*next));
      }
      return next->allFinite();
    };
    nmpc::OcpLoopOptions loop;
    loop.dt = 0.1;
    loop.steps = 100;
    const auto run = nmpc::SimulateOcpLoop(solver, plant, nmpc::NoParameters(), x0, loop);
    const Eigen::Vector3d& xf = run.final_state;
    const Loop l{name, std::hypot(xf[0] - problem.goal_x, xf[1] - problem.goal_y), clearance,
                 run.control_ms.median, run.control_ms.max, run.failures, run.plant_failed};
    std::printf("closed loop 10 s, %-5s: final (%.4f, %.4f, %.4f), goal error %.2e m, min "
                "clearance %.2e m, %.2f ms median, %.2f ms max, %d failures\n",
                name, xf[0], xf[1], xf[2], l.goal_error, l.clearance, l.median_ms, l.max_ms,
                l.failures);
    return l;
  };
  nmpc::SqpSolver<UnicycleObstacle> mpc(problem, constraints, so);
  nmpc::SqpOptions ro = so;
  ro.real_time_iteration = true;
  nmpc::SqpSolver<UnicycleObstacle> rti(problem, constraints, ro);
  std::vector<Eigen::Vector3d> xs;
  std::vector<Eigen::Vector2d> us;
  for (int k = 0; k <= kN; ++k) xs.push_back(sqp.state(k));
  for (int k = 0; k < kN; ++k) us.push_back(sqp.input(k));
  rti.SetInitialGuess(xs, us);
  nmpc::OcpIpopt<UnicycleObstacle> ipopt_mpc(problem, constraints, io);
  const Loop loops[] = {drive(&mpc, "sqp"), drive(&rti, "rti"), drive(&ipopt_mpc, "ipopt")};

  bool ok = true;
  auto check = [&](bool pass, const char* what) {
    if (!pass) std::printf("FAILED: %s\n", what);
    ok = ok && pass;
  };
  check(s_sqp.status == nmpc::Status::kConverged, "the SQP converges");
  check(s_ip.status == nmpc::Status::kConverged, "Ipopt converges");
  // Both stop near their KKT tolerances, which leaves the plans 1e-7 ..
  // 3e-7 apart (measured); the other local solutions this problem has with
  // nearby weights differ by 4e-2 and more, a pass above the disc by ~1 m.
  check(dx <= 1e-5 && du <= 1e-5, "the same plan (states and inputs within 1e-5)");
  check(std::abs(s_sqp.cost - s_ip.cost) <= 1e-7 * s_ip.cost, "the same cost (relative 1e-7)");
  // Active: h reaches its bound at some stage (1e-6 m^2, 1 um in distance;
  // 2.2 m^2 on the straight line); satisfied: nowhere below it.
  check(h_sqp - 0.01 <= 1e-6 && h_ip - 0.01 <= 1e-6, "the obstacle constraint is active");
  check(h_sqp - 0.01 >= -1e-9 && h_ip - 0.01 >= -1e-9, "the obstacle constraint holds");
  for (const Loop& l : loops) {
    const std::string who = std::string(l.name) + ": ";
    check(l.goal_error <= 0.02, (who + "the closed loop ends within 2 cm of the goal").c_str());
    check(l.clearance > 0.0, (who + "the closed loop never enters the disc").c_str());
    check(l.failures == 0 && !l.plant_failed, (who + "no failed step").c_str());
  }
  return ok ? 0 : 1;
}
