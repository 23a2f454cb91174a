// Cart-pole swing-up with the general optimal-control layer: a user's own
// system, cost and constraints in one file, nothing changed in the library.
//
// Cart 1 kg on a track, pole 0.1 kg as a point mass at the end of a
// massless 0.5 m rod; theta = 0 hanging down, pi upright. From hanging
// straight down, swing up and hold the pole upright with the cart back at
// 0, |F| <= 20 N, cart travel |x| <= 1 m as a state constraint (hard, and
// soft), by the Gauss-Newton SQP and by its real-time iteration. The plant
// is richer than the model: viscous cart friction (0.2 N s/m) the
// controller does not know, integrated with 10 RK4 substeps per period.
//
// Run: build/examples/cart_pole_swing_up   (exit status 0 when every run
// is upright within 5 s and held, and never past the track limits)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "nmpc/check/ocp_jacobian_check.h"
#include "nmpc/ocp/sqp_solver.h"
#include "nmpc/sim/ocp_closed_loop.h"

// The system: x = (cart position, pole angle, their rates), u = force (N).
struct CartPole {
  static constexpr int kNx = 4, kNu = 1;
  double cart_mass = 1.0, pole_mass = 0.1, length = 0.5, g = 9.81;
  double cart_friction = 0.0;  // N s/m (the plant has some, the model none)

  template <typename T>
  bool operator()(const T* x, const T* u, T* xdot) const {
    using std::cos;
    using std::sin;
    const T s = sin(x[1]), c = cos(x[1]);
    const T force = u[0] - T(cart_friction) * x[2];
    const T den = T(cart_mass) + T(pole_mass) * s * s;
    xdot[0] = x[2];
    xdot[1] = x[3];
    xdot[2] = (force + T(pole_mass) * s * (T(length) * x[3] * x[3] + T(g) * c)) / den;
    xdot[3] = (-force * c - T(pole_mass * length) * x[3] * x[3] * c * s -
               T(cart_mass + pole_mass) * T(g) * s) /
              (T(length) * den);
    return true;
  }
};

// The problem: drive to (0, pi, 0, 0) with a small force cost.
struct CartPoleSwingUp {
  static constexpr int kNx = 4, kNu = 1, kNr = 5, kNrN = 4;
  nmpc::DiscreteModel<CartPole> model{CartPole{}, {0.05, 2, nmpc::IntegrationMethod::kRk4}};
  double dt() const { return model.discretization.dt; }

  template <typename T>
  bool Dynamics(const T* x, const T* u, const double*, T* x_next) const {
    return model(x, u, x_next);
  }
  template <typename T>
  bool Residual(const T* x, const T* u, const double*, T* r) const {
    r[0] = T(3.0) * x[0];
    r[1] = T(3.0) * (x[1] - T(M_PI));
    r[2] = T(0.3) * x[2];
    r[3] = T(0.3) * x[3];
    r[4] = T(0.1) * u[0];
    return true;
  }
  template <typename T>
  bool TerminalResidual(const T* x, const double*, T* r) const {
    r[0] = T(10.0) * x[0];
    r[1] = T(10.0) * (x[1] - T(M_PI));
    r[2] = T(3.0) * x[2];
    r[3] = T(3.0) * x[3];
    return true;
  }
};

struct Outcome {
  double upright_time = INFINITY;  // s, from when on |theta - pi| < 0.1 rad, |x| < 0.1 m
  double max_travel = 0.0;         // m, largest |x| in closed loop (the plant's, every substep)
  double max_force = 0.0;
  double median_ms = 0.0, max_ms = 0.0;
  int failures = 0;
};

template <class Run>
Outcome Evaluate(const Run& run) {
  Outcome o;
  for (const auto& s : run.steps) {
    o.max_force = std::max(o.max_force, std::abs(s.u[0]));
    const bool up = std::abs(s.x[1] - M_PI) < 0.1 && std::abs(s.x[0]) < 0.1;
    if (!up) {
      o.upright_time = INFINITY;
    } else if (!std::isfinite(o.upright_time)) {
      o.upright_time = s.t;
    }
  }
  o.median_ms = run.control_ms.median;
  o.max_ms = run.control_ms.max;
  o.failures = run.failures;
  return o;
}

// Every Jacobian the solvers use (the Jets) against central differences,
// at a few states around the swing: the largest relative error.
double CheckJacobians() {
  double worst = 0.0;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector4d x(0.3 * std::sin(i), 0.33 * i, std::cos(i), 2.0 * std::sin(3.0 * i));
    const Eigen::Matrix<double, 1, 1> u(15.0 * std::cos(2.0 * i));
    for (const auto& e : nmpc::CheckOcpJacobians(CartPoleSwingUp{}, x, u, {})) {
      worst = std::max(worst, e.cmp.max_rel_err);
    }
  }
  return worst;
}

int main() {
  const double jacobian_error = CheckJacobians();
  std::printf("Jacobians against central differences: max rel err %.1e\n", jacobian_error);
  if (!(jacobian_error <= 1e-6)) return 1;
  CartPole plant_model;
  plant_model.cart_friction = 0.2;
  // 10 RK4 substeps a period, the cart's travel recorded at each of them
  // (between the controller's samples too).
  double travel = 0.0;
  auto plant = [&](const Eigen::Vector4d& x, const Eigen::Matrix<double, 1, 1>& u,
                   Eigen::Vector4d* next) {
    *next = x;
    for (int i = 0; i < 10; ++i) {
      if (!nmpc::Discretize(plant_model, {0.005, 1}, next->data(), u.data(), next->data())) {
        return false;
      }
      travel = std::max(travel, std::abs((*next)[0]));
    }
    return next->allFinite();
  };
  nmpc::OcpLoopOptions loop;
  loop.dt = 0.05;
  loop.steps = 200;  // 10 s
  const Eigen::Vector4d x0(0.0, 0.0, 0.0, 0.0);

  struct Case {
    const char* name;
    bool track, soft, rti;
  };
  const Case cases[] = {{"sqp, no track limit", false, false, false},
                        {"sqp, hard |x| <= 1", true, false, false},
                        {"sqp, soft |x| <= 1", true, true, false},
                        {"rti, hard |x| <= 1", true, false, true}};
  bool ok = true;
  std::printf("%-22s %10s %10s %9s %10s %9s %8s\n", "run", "upright_s", "max|x|_m", "max|F|",
              "median_ms", "max_ms", "failures");
  for (const Case& c : cases) {
    nmpc::OcpConstraints<CartPoleSwingUp> constraints;
    constraints.BoundInput(0, -20.0, 20.0);
    if (c.track) {
      // Hard, backed off by 1 cm: held at 1 m on the plan, the cart ran
      // 2.9 mm past it between the samples (measured at the plant's
      // substeps). Soft: kept 2 cm inside.
      auto& track = constraints.BoundState(0, -1.0, 1.0);
      if (c.soft) {
        track.Soft(1e3, 1e3).BackOff(0.02);
      } else {
        track.BackOff(0.01);
      }
    }
    nmpc::SqpOptions options;
    options.horizon = 40;  // 2 s
    options.max_iterations = 100;  // the first solve, from hanging, takes about 60
    options.real_time_iteration = c.rti;
    nmpc::SqpSolver<CartPoleSwingUp> sqp(CartPoleSwingUp{}, constraints, options);
    if (c.rti) {
      // The real-time iteration takes one step per period: give it the
      // converged plan of the first state to start from.
      nmpc::SqpOptions first = options;
      first.real_time_iteration = false;
      nmpc::SqpSolver<CartPoleSwingUp> init(CartPoleSwingUp{}, constraints, first);
      init.Solve(x0);
      std::vector<Eigen::Vector4d> xs;
      std::vector<Eigen::Matrix<double, 1, 1>> us;
      for (int k = 0; k <= options.horizon; ++k) xs.push_back(init.state(k));
      for (int k = 0; k < options.horizon; ++k) us.push_back(init.input(k));
      sqp.SetInitialGuess(xs, us);
    }
    travel = 0.0;
    const auto run = nmpc::SimulateOcpLoop(&sqp, plant, nmpc::NoParameters(), x0, loop);
    Outcome o = Evaluate(run);
    o.max_travel = travel;  // the samples are among the substeps
    std::printf("%-22s %10.2f %10.4f %9.3f %10.3f %9.3f %8d\n", c.name, o.upright_time,
                o.max_travel, o.max_force, o.median_ms, o.max_ms, o.failures);
    // Without the track limit the swing-up runs past 1 m: the limit binds.
    const bool within = c.track ? o.max_travel <= 1.0 + 1e-6 : o.max_travel > 1.0;
    const bool pass = o.upright_time <= 5.0 && within && o.max_force <= 20.0 + 1e-9 &&
                      o.failures == 0 && !run.plant_failed;
    if (!pass) std::printf("  FAILED: %s\n", c.name);
    ok = ok && pass;
  }
  return ok ? 0 : 1;
}
