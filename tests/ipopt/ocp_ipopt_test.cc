#include "nmpc/ipopt/ocp_ipopt.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

namespace nmpc {
namespace {

// ---------------------------------------------------------------------------
// Problems of the tests.

struct UnicycleModel {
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

// Drive a unicycle (x, y, heading; inputs speed, turn rate) from the origin
// to (3, 0), around a disc (centre p[0], p[1], radius p[2]: the stage
// parameters) kept out by the path constraint h >= 0, and end within 0.05
// of the goal (terminal constraint |e|^2 <= 0.05^2). RK4, dt = 0.2 s.
struct UnicycleObstacle {
  static constexpr int kNx = 3, kNu = 2, kNr = 4, kNrN = 3, kNp = 3, kNh = 1, kNhN = 1;
  DiscreteModel<UnicycleModel> model{UnicycleModel{}, {0.2, 1, IntegrationMethod::kRk4}};
  double goal_x = 3.0, goal_y = 0.0;

  template <typename T>
  bool Dynamics(const T* x, const T* u, const double*, T* x_next) const {
    return model(x, u, x_next);
  }
  template <typename T>
  bool Residual(const T* x, const T* u, const double*, T* r) const {
    r[0] = 0.3 * (x[0] - goal_x);
    r[1] = 0.3 * (x[1] - goal_y);
    r[2] = 0.5 * u[0];
    r[3] = T(0.5) * u[1];
    return true;
  }
  template <typename T>
  bool TerminalResidual(const T* x, const double*, T* r) const {
    r[0] = 3.0 * (x[0] - goal_x);
    r[1] = 3.0 * (x[1] - goal_y);
    r[2] = x[2];
    return true;
  }
  template <typename T>
  bool PathConstraint(const T* x, const T*, const double* p, T* h) const {
    const T dx = x[0] - p[0], dy = x[1] - p[1];
    h[0] = dx * dx + dy * dy - p[2] * p[2];
    return true;
  }
  template <typename T>
  bool TerminalConstraint(const T* x, const double*, T* h) const {
    const T dx = x[0] - goal_x, dy = x[1] - goal_y;
    h[0] = dx * dx + dy * dy;
    return true;
  }
};

// A double integrator (position, velocity; input acceleration), exact
// zero-order-hold map, tracking position 1 at rest. Linear-quadratic.
struct DoubleIntegrator {
  static constexpr int kNx = 2, kNu = 1, kNr = 3, kNrN = 2;
  static constexpr double kDt = 0.1;
  template <typename T>
  bool Dynamics(const T* x, const T* u, const double*, T* x_next) const {
    x_next[0] = x[0] + kDt * x[1] + (0.5 * kDt * kDt) * u[0];
    x_next[1] = x[1] + kDt * u[0];
    return true;
  }
  template <typename T>
  bool Residual(const T* x, const T* u, const double*, T* r) const {
    r[0] = x[0] - 1.0;
    r[1] = 0.3 * x[1];
    r[2] = 0.1 * u[0];
    return true;
  }
  template <typename T>
  bool TerminalResidual(const T* x, const double*, T* r) const {
    r[0] = 3.0 * (x[0] - 1.0);
    r[1] = 3.0 * x[1];
    return true;
  }
};

IpoptOptions TightIpopt() {
  IpoptOptions o;
  o.tolerance = 1e-10;
  o.max_iterations = 500;
  o.max_cpu_time = 30.0;
  return o;
}

// Both transcriptions (OcpIpoptOptions::transcription): the tests below
// that hold for each run on each.
using Transcription = OcpIpoptOptions::Transcription;
constexpr Transcription kTranscriptions[] = {Transcription::kMultipleShooting,
                                             Transcription::kCondensed};
const char* Name(Transcription t) {
  return t == Transcription::kCondensed ? "condensed" : "multiple shooting";
}

constexpr int kUnicycleN = 20;

OcpConstraints<UnicycleObstacle> UnicycleConstraints() {
  OcpConstraints<UnicycleObstacle> c;
  c.BoundInput(0, -1.0, 1.0);
  c.BoundInput(1, -2.0, 2.0);
  c.BoundPath(0, 0.0, INFINITY);
  c.BoundTerminal(0, -INFINITY, 0.05 * 0.05);
  return c;
}

template <class Solver>
void SetObstacle(Solver* s, int N) {
  for (int k = 0; k <= N; ++k) s->SetParameter(k, Eigen::Vector3d(1.5, 0.1, 0.5));
}

// The obstacle makes the problem non-convex: from u = 0 the condensed
// transcription's iterates go above the disc, to another local minimum
// (cost 5.15 against 4.44, where the Gauss-Newton iteration also creeps:
// 500 iterations at stationarity 4e-4). The tests compare like with like:
// for it, a start that steers below the disc (speed 0.8; turn right, on,
// left, back), the states simulated from x0.
template <class Solver>
void GuessBelowTheObstacle(Solver* s, int N, const Eigen::Vector3d& x0) {
  std::vector<Eigen::Vector2d> u(N);
  for (int k = 0; k < N; ++k) {
    const double turn = k < 3 ? -1.0 : k < 9 ? 0.0 : k < 15 ? 1.0 : k < 18 ? -1.0 : 0.0;
    u[k] = Eigen::Vector2d(0.8, turn);
  }
  std::vector<Eigen::Vector3d> x(N + 1, x0);
  UnicycleObstacle problem;
  for (int k = 0; k < N; ++k) problem.Dynamics(x[k].data(), u[k].data(), nullptr, x[k + 1].data());
  s->SetInitialGuess(x, u);
}

// ---------------------------------------------------------------------------
// (a) KKT conditions of the unicycle's solution, checked with the problem's
// functions on doubles and central differences only; the solver contributes
// its primal solution and multipliers.

// cost + pi_0'(x0 - x_0) + sum pi_{k+1}'(f_k - x_{k+1}) + sum mu' g over the
// inequality rows, with W = (x_0..x_N, u_0..u_{N-1}) stacked in the test's
// own order.
struct UnicycleLagrangian {
  UnicycleObstacle problem;
  int N;
  Eigen::Vector3d x0, p;
  Eigen::VectorXd pi;                 // 3 (N + 1): x_0 = x0, then the defects
  Eigen::VectorXd mu_path, mu_input;  // N, 2 N
  double mu_terminal = 0.0;

  double operator()(const Eigen::VectorXd& W) const {
    auto x = [&](int k) { return W.segment<3>(3 * k); };
    auto u = [&](int k) { return W.segment<2>(3 * (N + 1) + 2 * k); };
    double L = 0.0;
    for (int k = 0; k < N; ++k) {
      Eigen::Vector3d xk = x(k), next;
      Eigen::Vector2d uk = u(k);
      Eigen::Vector4d r;
      double h;
      problem.Residual(xk.data(), uk.data(), p.data(), r.data());
      problem.Dynamics(xk.data(), uk.data(), p.data(), next.data());
      problem.PathConstraint(xk.data(), uk.data(), p.data(), &h);
      L += 0.5 * r.squaredNorm() + pi.segment<3>(3 * (k + 1)).dot(next - x(k + 1)) +
           mu_path[k] * h + mu_input.segment<2>(2 * k).dot(uk);
    }
    Eigen::Vector3d xN = x(N), rN;
    double hN;
    problem.TerminalResidual(xN.data(), p.data(), rN.data());
    problem.TerminalConstraint(xN.data(), p.data(), &hN);
    L += 0.5 * rN.squaredNorm() + mu_terminal * hN + pi.head<3>().dot(x0 - x(0));
    return L;
  }
};

Eigen::VectorXd CentralGradient(const std::function<double(const Eigen::VectorXd&)>& f,
                                const Eigen::VectorXd& x, double h) {
  Eigen::VectorXd g(x.size());
  for (int i = 0; i < x.size(); ++i) {
    Eigen::VectorXd a = x, b = x;
    a[i] += h;
    b[i] -= h;
    g[i] = (f(a) - f(b)) / (2 * h);
  }
  return g;
}

TEST(OcpIpoptUnicycle, SolutionSatisfiesKktConditionsComputedIndependently) {
  const int N = kUnicycleN;
  using Hessian = OcpIpoptOptions::Hessian;
  const std::pair<Hessian, Transcription> configurations[] = {
      {Hessian::kExact, Transcription::kMultipleShooting},
      {Hessian::kGaussNewton, Transcription::kMultipleShooting},
      {Hessian::kGaussNewton, Transcription::kCondensed}};
  for (const auto& [hessian, transcription] : configurations) {
    SCOPED_TRACE(Name(transcription));
    OcpIpoptOptions o;
    o.horizon = N;
    o.ipopt = TightIpopt();
    o.hessian = hessian;
    o.transcription = transcription;
    OcpIpopt<UnicycleObstacle> solver(UnicycleObstacle{}, UnicycleConstraints(), o);
    SetObstacle(&solver, N);
    const Eigen::Vector3d x0(0.0, 0.0, 0.0);
    if (transcription == Transcription::kCondensed) GuessBelowTheObstacle(&solver, N, x0);
    const OcpSummary s = solver.Solve(x0);
    ASSERT_EQ(s.status, Status::kConverged) << s.BriefReport();

    UnicycleObstacle problem;
    UnicycleLagrangian lag{problem, N, x0, Eigen::Vector3d(1.5, 0.1, 0.5),
                           Eigen::VectorXd(3 * (N + 1)), Eigen::VectorXd(N),
                           Eigen::VectorXd(2 * N)};
    Eigen::VectorXd W(3 * (N + 1) + 2 * N);
    lag.pi.head<3>() = solver.dynamics_multiplier(0);
    for (int k = 0; k <= N; ++k) W.segment<3>(3 * k) = solver.state(k);
    for (int k = 0; k < N; ++k) {
      W.segment<2>(3 * (N + 1) + 2 * k) = solver.input(k);
      lag.pi.segment<3>(3 * (k + 1)) = solver.dynamics_multiplier(k + 1);
      lag.mu_path[k] = solver.path_multiplier(k)[0];
      lag.mu_input.segment<2>(2 * k) = solver.input_bound_multiplier(k);
    }
    lag.mu_terminal = solver.terminal_multiplier()[0];

    // Stationarity in every x_k, u_k.
    const Eigen::VectorXd grad = CentralGradient(lag, W, 1e-6);
    EXPECT_LT(grad.cwiseAbs().maxCoeff(), 1e-5) << grad.transpose();

    // Primal feasibility and the multipliers' signs and complementarity.
    const Eigen::Vector3d p(1.5, 0.1, 0.5);
    EXPECT_LT((solver.state(0) - x0).norm(), 1e-9);
    int active_path = 0;
    for (int k = 0; k < N; ++k) {
      Eigen::Vector3d next;
      double h;
      problem.Dynamics(solver.state(k).data(), solver.input(k).data(), p.data(), next.data());
      problem.PathConstraint(solver.state(k).data(), solver.input(k).data(), p.data(), &h);
      EXPECT_LT((next - solver.state(k + 1)).cwiseAbs().maxCoeff(), 1e-8) << k;
      EXPECT_GT(h, -1e-8) << k;
      const double mu = solver.path_multiplier(k)[0];
      EXPECT_LT(mu, 1e-8) << "lower bound h >= 0: mu <= 0, stage " << k;
      EXPECT_LT(std::abs(mu * h), 1e-7) << k;
      if (mu < -1e-3) ++active_path;
      const Eigen::Vector2d hi(1.0, 2.0);
      for (int i = 0; i < 2; ++i) {
        const double u = solver.input(k)[i], m = solver.input_bound_multiplier(k)[i];
        EXPECT_LE(std::abs(u), hi[i] + 1e-8);
        EXPECT_LT(std::abs(m) * (hi[i] - std::abs(u)), 1e-7) << k << " " << i;
        // Signs where the bound is clearly inactive (Ipopt relaxes bounds by
        // its bound_relax_factor, 1e-8, so near-active ones keep tiny values).
        if (u < hi[i] - 1e-4) {
          EXPECT_LT(m, 1e-6);
        }
        if (u > -hi[i] + 1e-4) {
          EXPECT_GT(m, -1e-6);
        }
      }
    }
    double hN;
    problem.TerminalConstraint(solver.state(N).data(), p.data(), &hN);
    EXPECT_LT(hN, 0.05 * 0.05 + 2e-8);  // within Ipopt's bound relaxation
    EXPECT_GT(solver.terminal_multiplier()[0], 1e-3) << "the terminal constraint is active";
    EXPECT_NEAR(hN, 0.05 * 0.05, 2e-8);
    EXPECT_GE(active_path, 1) << "the obstacle should bind";
    // The route goes below the disc (its centre is above the straight line).
    double min_y = 0.0;
    for (int k = 0; k <= N; ++k) min_y = std::min(min_y, solver.state(k)[1]);
    EXPECT_LT(min_y, -0.3);
    EXPECT_LT(s.equality, 1e-8);
    EXPECT_LT(s.stationarity, 1e-6);
    EXPECT_GT(s.cost, 0.0);
    EXPECT_GT(s.evaluations, 0);
  }
}

TEST(OcpIpoptUnicycle, ExactAndGaussNewtonHessiansAndBothTranscriptionsReachTheSameSolution) {
  const int N = kUnicycleN;
  OcpSummary summary[3];
  std::vector<Eigen::VectorXd> trajectory(3);
  int i = 0;
  using Hessian = OcpIpoptOptions::Hessian;
  const std::pair<Hessian, Transcription> configurations[] = {
      {Hessian::kGaussNewton, Transcription::kMultipleShooting},
      {Hessian::kExact, Transcription::kMultipleShooting},
      {Hessian::kGaussNewton, Transcription::kCondensed}};
  for (const auto& [hessian, transcription] : configurations) {
    OcpIpoptOptions o;
    o.horizon = N;
    o.ipopt = TightIpopt();
    o.hessian = hessian;
    o.transcription = transcription;
    OcpIpopt<UnicycleObstacle> solver(UnicycleObstacle{}, UnicycleConstraints(), o);
    SetObstacle(&solver, N);
    if (transcription == Transcription::kCondensed) {
      GuessBelowTheObstacle(&solver, N, Eigen::Vector3d::Zero());
    }
    summary[i] = solver.Solve(Eigen::Vector3d::Zero());
    std::printf("%s %s: %s\n", Name(transcription),
                hessian == Hessian::kExact ? "exact" : "Gauss-Newton",
                summary[i].BriefReport().c_str());
    ASSERT_EQ(summary[i].status, Status::kConverged) << summary[i].BriefReport();
    trajectory[i].resize(5 * N + 3);
    for (int k = 0; k <= N; ++k) trajectory[i].segment<3>(3 * k) = solver.state(k);
    for (int k = 0; k < N; ++k) trajectory[i].segment<2>(3 * N + 3 + 2 * k) = solver.input(k);
    ++i;
  }
  EXPECT_LT((trajectory[0] - trajectory[1]).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_NEAR(summary[0].cost, summary[1].cost, 1e-8 * summary[1].cost);
  EXPECT_LT((trajectory[0] - trajectory[2]).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_NEAR(summary[0].cost, summary[2].cost, 1e-8 * summary[0].cost);
  EXPECT_LE(summary[1].iterations, summary[0].iterations)
      << "exact " << summary[1].BriefReport() << "\nGN " << summary[0].BriefReport();
}

TEST(OcpIpoptUnicycle, WarmStartAndShift) {
  for (Transcription t : kTranscriptions) {
  SCOPED_TRACE(Name(t));
  const int N = kUnicycleN;
  OcpIpoptOptions o;
  o.horizon = N;
  o.ipopt = TightIpopt();
  o.transcription = t;
  if (t == Transcription::kMultipleShooting) o.hessian = OcpIpoptOptions::Hessian::kExact;
  OcpIpopt<UnicycleObstacle> solver(UnicycleObstacle{}, UnicycleConstraints(), o);
  SetObstacle(&solver, N);
  if (t == Transcription::kCondensed) GuessBelowTheObstacle(&solver, N, Eigen::Vector3d::Zero());
  const OcpSummary cold = solver.Solve(Eigen::Vector3d::Zero());
  ASSERT_EQ(cold.status, Status::kConverged) << cold.BriefReport();
  std::vector<Eigen::Vector3d> x(N + 1);
  std::vector<Eigen::Vector2d> u(N);
  for (int k = 0; k <= N; ++k) x[k] = solver.state(k);
  for (int k = 0; k < N; ++k) u[k] = solver.input(k);

  // From its own solution: (almost) nothing to do, the same solution.
  const OcpSummary again = solver.Solve(Eigen::Vector3d::Zero());
  ASSERT_EQ(again.status, Status::kConverged) << again.BriefReport();
  // (The exact Hessian converges quadratically: a few iterations; the
  // Gauss-Newton one creeps on towards the tolerance, 81 -> 32 measured.)
  if (o.hessian == OcpIpoptOptions::Hessian::kExact) {
    EXPECT_LE(again.iterations, 5);
  }
  EXPECT_LT(again.iterations, cold.iterations / 2);
  for (int k = 0; k <= N; ++k) EXPECT_LT((solver.state(k) - x[k]).norm(), 1e-6);

  solver.ShiftWarmStart();
  for (int k = 0; k + 1 < N; ++k) {
    EXPECT_LT((solver.state(k) - x[k + 1]).norm(), 1e-6) << k;
    EXPECT_LT((solver.input(k) - u[k + 1]).norm(), 1e-6) << k;
  }
  EXPECT_LT((solver.input(N - 1) - u[N - 1]).norm(), 1e-6);
  Eigen::Vector3d expected_last;
  UnicycleObstacle().Dynamics(solver.state(N - 1).data(), solver.input(N - 1).data(), nullptr,
                              expected_last.data());
  EXPECT_LT((solver.state(N) - expected_last).norm(), 1e-12);

  const OcpSummary shifted = solver.Solve(x[1]);
  ASSERT_EQ(shifted.status, Status::kConverged) << shifted.BriefReport();
  EXPECT_LT(shifted.iterations, cold.iterations) << shifted.BriefReport();
  EXPECT_LT((solver.state(0) - x[1]).norm(), 1e-12);
  }
}

// ---------------------------------------------------------------------------
// (b) The linear-quadratic problem against a dense KKT solve with Eigen.

constexpr int kLqN = 30;

// minimise 1/2 |R W - c|^2 s.t. E W = d (dynamics, x_0, and any fixed
// inputs), W = (x_0..x_N, u_0..u_{N-1}); returns W and the multipliers nu
// (cost gradient + E' nu = 0).
struct DenseQp {
  Eigen::VectorXd W, nu;
};
// `terminal`: the weight of the terminal residual (3, DoubleIntegrator's;
// 0: none, TerminalFreeDoubleIntegrator's).
DenseQp SolveDoubleIntegratorQp(const Eigen::Vector2d& x0, const std::vector<int>& fixed,
                                const std::vector<double>& fixed_value, int N = kLqN,
                                double terminal = 3.0) {
  const int nx = 2, nw = 2 * (N + 1) + N;
  const double dt = DoubleIntegrator::kDt;
  auto xi = [&](int k) { return 2 * k; };
  auto ui = [&](int k) { return 2 * (N + 1) + k; };
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(3 * N + 2, nw);
  Eigen::VectorXd c = Eigen::VectorXd::Zero(3 * N + 2);
  for (int k = 0; k < N; ++k) {
    R(3 * k, xi(k)) = 1.0;
    c[3 * k] = 1.0;
    R(3 * k + 1, xi(k) + 1) = 0.3;
    R(3 * k + 2, ui(k)) = 0.1;
  }
  R(3 * N, xi(N)) = terminal;
  c[3 * N] = terminal;
  R(3 * N + 1, xi(N) + 1) = terminal;
  const int ne = nx * (N + 1) + static_cast<int>(fixed.size());
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(ne, nw);
  Eigen::VectorXd d = Eigen::VectorXd::Zero(ne);
  E.block(0, 0, 2, 2).setIdentity();  // x_0 - x0 = 0
  d.head<2>() = x0;
  Eigen::Matrix2d A;
  A << 1.0, dt, 0.0, 1.0;
  const Eigen::Vector2d B(0.5 * dt * dt, dt);
  for (int k = 0; k < N; ++k) {  // A x_k + B u_k - x_{k+1} = 0, the solver's sign
    E.block(2 + 2 * k, xi(k), 2, 2) = A;
    E.block(2 + 2 * k, ui(k), 2, 1) = B;
    E.block(2 + 2 * k, xi(k + 1), 2, 2) = -Eigen::Matrix2d::Identity();
  }
  for (size_t j = 0; j < fixed.size(); ++j) {
    E(nx * (N + 1) + j, ui(fixed[j])) = 1.0;
    d[nx * (N + 1) + j] = fixed_value[j];
  }
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(nw + ne, nw + ne);
  K.topLeftCorner(nw, nw) = R.transpose() * R;
  K.topRightCorner(nw, ne) = E.transpose();
  K.bottomLeftCorner(ne, nw) = E;
  Eigen::VectorXd rhs(nw + ne);
  rhs << R.transpose() * c, d;
  const Eigen::VectorXd sol = K.fullPivLu().solve(rhs);
  EXPECT_LT((K * sol - rhs).norm(), 1e-9);
  return {sol.head(nw), sol.tail(ne)};
}

TEST(OcpIpoptLinearQuadratic, MatchesADenseKktSolveWithoutActiveBounds) {
  for (Transcription t : kTranscriptions) {
  SCOPED_TRACE(Name(t));
  const int N = kLqN;
  OcpIpoptOptions o;
  o.horizon = N;
  o.ipopt = TightIpopt();
  o.transcription = t;
  OcpConstraints<DoubleIntegrator> c;
  c.BoundInput(0, -100.0, 100.0);  // never active
  OcpIpopt<DoubleIntegrator> solver(DoubleIntegrator{}, c, o);
  const Eigen::Vector2d x0(-0.5, 0.2);
  const OcpSummary s = solver.Solve(x0);
  ASSERT_EQ(s.status, Status::kConverged) << s.BriefReport();
  const DenseQp qp = SolveDoubleIntegratorQp(x0, {}, {});
  for (int k = 0; k <= N; ++k) {
    EXPECT_LT((solver.state(k) - qp.W.segment<2>(2 * k)).norm(), 1e-7) << k;
  }
  double cost = 0.0;
  for (int k = 0; k < N; ++k) {
    EXPECT_NEAR(solver.input(k)[0], qp.W[2 * (N + 1) + k], 1e-7) << k;
    EXPECT_LT((solver.dynamics_multiplier(k + 1) - qp.nu.segment<2>(2 + 2 * k)).norm(), 1e-6)
        << k;
    const Eigen::Vector2d x = qp.W.segment<2>(2 * k);
    const double u = qp.W[2 * (N + 1) + k];
    cost += 0.5 * ((x[0] - 1) * (x[0] - 1) + 0.09 * x[1] * x[1] + 0.01 * u * u);
  }
  // The dense rows are x_0 - x0 = 0; pi_0 multiplies x0 - x_0.
  EXPECT_LT((solver.dynamics_multiplier(0) + qp.nu.head<2>()).norm(), 1e-6);
  EXPECT_GT(qp.nu.head<2>().norm(), 0.1);
  const Eigen::Vector2d xN = qp.W.segment<2>(2 * N);
  cost += 0.5 * 9.0 * ((xN[0] - 1) * (xN[0] - 1) + xN[1] * xN[1]);
  EXPECT_NEAR(s.cost, cost, 1e-8 * cost);
  }
}

TEST(OcpIpoptLinearQuadratic, ActiveInputBoundsMatchTheActiveSetSolve) {
  for (Transcription t : kTranscriptions) {
  SCOPED_TRACE(Name(t));
  const int N = kLqN;
  const double limit = 1.0;
  OcpIpoptOptions o;
  o.horizon = N;
  o.ipopt = TightIpopt();
  o.transcription = t;
  OcpConstraints<DoubleIntegrator> c;
  c.BoundInput(0, -limit, limit);
  OcpIpopt<DoubleIntegrator> solver(DoubleIntegrator{}, c, o);
  const Eigen::Vector2d x0(-0.5, 0.2);
  const OcpSummary s = solver.Solve(x0);
  ASSERT_EQ(s.status, Status::kConverged) << s.BriefReport();

  // The active set read off the solution; the QP with those inputs fixed at
  // their bounds is then solved densely. Its solution satisfies the KKT
  // conditions of the bounded QP (convex, so: the optimum) when the free
  // inputs are within the bounds and the fixed ones' multipliers push
  // outwards; the solver's solution and multipliers must equal it.
  std::vector<int> fixed;
  std::vector<double> value;
  for (int k = 0; k < N; ++k) {
    if (std::abs(solver.input(k)[0]) > limit - 1e-6) {
      fixed.push_back(k);
      value.push_back(solver.input(k)[0] > 0 ? limit : -limit);
    }
  }
  ASSERT_GE(fixed.size(), 2u) << "the bound should be active on the first steps";
  const DenseQp qp = SolveDoubleIntegratorQp(x0, fixed, value);
  for (int k = 0; k <= N; ++k) {
    EXPECT_LT((solver.state(k) - qp.W.segment<2>(2 * k)).norm(), 1e-7) << k;
  }
  for (int k = 0; k < N; ++k) {
    const double u = qp.W[2 * (N + 1) + k];
    EXPECT_NEAR(solver.input(k)[0], u, 1e-7) << k;
    EXPECT_LE(std::abs(u), limit + 1e-12) << k;
  }
  for (size_t j = 0; j < fixed.size(); ++j) {
    const double nu = qp.nu[2 * (N + 1) + j];
    EXPECT_GT(nu * value[j], 0.0) << "multiplier of u_" << fixed[j] << " pushes outwards";
    EXPECT_NEAR(solver.input_bound_multiplier(fixed[j])[0], nu, 1e-6) << fixed[j];
  }
  // The unbounded optimum would use more than the limit.
  const DenseQp free = SolveDoubleIntegratorQp(x0, {}, {});
  EXPECT_GT(free.W.segment(2 * (N + 1), N).cwiseAbs().maxCoeff(), 1.5 * limit);
  }
}

TEST(OcpIpoptLinearQuadratic, BackOffMarginTightensTheStateBound) {
  for (Transcription t : kTranscriptions) {
  SCOPED_TRACE(Name(t));
  const int N = kLqN;
  OcpIpoptOptions o;
  o.horizon = N;
  o.ipopt = TightIpopt();
  o.transcription = t;
  OcpConstraints<DoubleIntegrator> c;
  c.BoundState(0, -INFINITY, 0.8).BackOff(0.1);  // the reference 1 is beyond: active
  OcpIpopt<DoubleIntegrator> solver(DoubleIntegrator{}, c, o);
  const OcpSummary s = solver.Solve(Eigen::Vector2d(0.0, 0.0));
  ASSERT_EQ(s.status, Status::kConverged) << s.BriefReport();
  double max_p = -INFINITY;
  for (int k = 1; k <= N; ++k) max_p = std::max(max_p, solver.state(k)[0]);
  EXPECT_NEAR(max_p, 0.7, 1e-7);
  EXPECT_GT(solver.state_bound_multiplier(N)[0], 1e-3);
  }
}

// ---------------------------------------------------------------------------
// (c) Soft constraints. Moving at 1 m/s with |a| <= 1 m/s^2 and dt = 0.1 s,
// v <= 0.5 cannot hold at stage 1 (v_1 >= 0.9). Hard: a failure status. Soft
// with a large l1: brake at the limit until v = 0.5 (stage 5), so the
// violations are 0.4, 0.3, 0.2, 0.1 at stages 1 .. 4.
TEST(OcpIpoptSoft, InfeasibleHardBoundFailsAndTheSoftBoundReportsTheViolation) {
  for (Transcription t : kTranscriptions) {
  SCOPED_TRACE(Name(t));
  const int N = kLqN;
  OcpIpoptOptions o;
  o.horizon = N;
  o.ipopt = TightIpopt();
  o.transcription = t;
  const Eigen::Vector2d x0(0.0, 1.0);
  {
    OcpConstraints<DoubleIntegrator> c;
    c.BoundInput(0, -1.0, 1.0);
    c.BoundState(1, -INFINITY, 0.5);
    OcpIpopt<DoubleIntegrator> solver(DoubleIntegrator{}, c, o);
    OcpSummary s;
    EXPECT_NO_THROW(s = solver.Solve(x0));
    EXPECT_TRUE(IsFailure(s.status)) << s.BriefReport();
    EXPECT_NE(std::string(s.message), "");
    // The start it had: u = 0 and the states simulated from x0.
    for (int k = 0; k <= N; ++k) {
      EXPECT_NEAR(solver.state(k)[0], 0.1 * k, 1e-12) << k;
      EXPECT_NEAR(solver.state(k)[1], 1.0, 1e-12) << k;
    }
    for (int k = 0; k < N; ++k) EXPECT_EQ(solver.input(k)[0], 0.0) << k;
  }
  OcpConstraints<DoubleIntegrator> c;
  c.BoundInput(0, -1.0, 1.0);
  c.BoundState(1, -INFINITY, 0.5).Soft(100.0, 10.0);
  OcpIpopt<DoubleIntegrator> solver(DoubleIntegrator{}, c, o);
  const OcpSummary s = solver.Solve(x0);
  ASSERT_EQ(s.status, Status::kConverged) << s.BriefReport();
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(solver.input(k)[0], -1.0, 1e-6) << k;
  for (int k = 1; k <= 4; ++k) EXPECT_NEAR(solver.state(k)[1], 1.0 - 0.1 * k, 1e-6) << k;
  double violation = 0.0;
  for (int k = 1; k <= N; ++k) violation = std::max(violation, solver.state(k)[1] - 0.5);
  EXPECT_NEAR(violation, 0.4, 1e-6);
  EXPECT_NEAR(s.max_soft_violation, violation, 1e-7);
  // Ipopt's bound relaxation (1e-8) and its final primal infeasibility.
  EXPECT_LT(s.inequality, 2e-8);
  // The slack's price is at least l1 times the violations (0.4 + 0.3 + 0.2 + 0.1).
  EXPECT_GT(s.cost, 100.0 * 1.0);
  // On a violated soft row the multiplier is the slack's marginal price l1 + l2 s.
  EXPECT_NEAR(solver.state_bound_multiplier(1)[1], 100.0 + 10.0 * 0.4, 1e-5);
  }
}

// ---------------------------------------------------------------------------
// (d) Derivatives of the transcription against central differences of its
// values, at a random point.

struct DenseDerivatives {
  Eigen::VectorXd grad;
  Eigen::MatrixXd jac, hess;
};

DenseDerivatives Assemble(SparseNlp* nlp, const Eigen::VectorXd& x, double sigma,
                          const Eigen::VectorXd& lambda) {
  const SparseNlpStructure& s = nlp->structure();
  DenseDerivatives d;
  d.grad.resize(s.n());
  EXPECT_TRUE(nlp->EvalGradF(x.data(), true, d.grad.data()));
  std::vector<double> jv(s.jacobian_rows.size()), hv(s.hessian_rows.size());
  EXPECT_TRUE(nlp->EvalJacobian(x.data(), true, jv.data()));
  EXPECT_TRUE(nlp->EvalHessian(x.data(), true, sigma, lambda.data(), hv.data()));
  d.jac = Eigen::MatrixXd::Zero(s.m(), s.n());
  for (size_t k = 0; k < jv.size(); ++k) d.jac(s.jacobian_rows[k], s.jacobian_cols[k]) += jv[k];
  d.hess = Eigen::MatrixXd::Zero(s.n(), s.n());
  for (size_t k = 0; k < hv.size(); ++k) {
    EXPECT_GE(s.hessian_rows[k], s.hessian_cols[k]);
    d.hess(s.hessian_rows[k], s.hessian_cols[k]) += hv[k];
    if (s.hessian_rows[k] != s.hessian_cols[k]) {
      d.hess(s.hessian_cols[k], s.hessian_rows[k]) += hv[k];
    }
  }
  return d;
}

// The gradient and the Jacobian of the constraints by central differences
// of the NLP's values.
struct Differenced {
  Eigen::VectorXd grad;
  Eigen::MatrixXd jac;
};
Differenced CentralDifferences(SparseNlp* nlp, const Eigen::VectorXd& x, double h) {
  const SparseNlpStructure& s = nlp->structure();
  Differenced d{Eigen::VectorXd(s.n()), Eigen::MatrixXd(s.m(), s.n())};
  for (int i = 0; i < s.n(); ++i) {
    Eigen::VectorXd a = x, b = x;
    a[i] += h;
    b[i] -= h;
    double fa = NAN, fb = NAN;
    Eigen::VectorXd ga(s.m()), gb(s.m());
    EXPECT_TRUE(nlp->EvalF(a.data(), true, &fa) && nlp->EvalF(b.data(), true, &fb));
    EXPECT_TRUE(nlp->EvalG(a.data(), true, ga.data()) && nlp->EvalG(b.data(), true, gb.data()));
    d.grad[i] = (fa - fb) / (2 * h);
    d.jac.col(i) = (ga - gb) / (2 * h);
  }
  return d;
}

TEST(OcpIpoptDerivatives, ExactLagrangianHessianMatchesFiniteDifferences) {
  const int N = 4;
  OcpIpoptOptions o;
  o.horizon = N;
  o.hessian = OcpIpoptOptions::Hessian::kExact;
  OcpConstraints<UnicycleObstacle> c = UnicycleConstraints();
  c.BoundInput(1, -2.0, 2.0).Soft(1.0, 3.0);      // soft input: general rows and slacks
  c.BoundState(2, -1.0, 1.0).Soft(2.0, 0.5).BackOff(0.1);
  OcpIpopt<UnicycleObstacle> solver(UnicycleObstacle{}, c, o);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int k = 0; k <= N; ++k) {
    solver.SetParameter(k, Eigen::Vector3d(1.5 + 0.1 * k, 0.1 * uni(rng), 0.5));
  }
  SparseNlp& nlp = solver.nlp();
  const SparseNlpStructure& s = nlp.structure();
  ASSERT_GT(s.n(), 5 * N + 3) << "slacks expected";
  Eigen::VectorXd x(s.n()), lambda(s.m());
  for (int i = 0; i < s.n(); ++i) x[i] = uni(rng);
  for (int i = 5 * N + 3; i < s.n(); ++i) x[i] = std::abs(x[i]);
  for (int j = 0; j < s.m(); ++j) lambda[j] = 2.0 * uni(rng);
  const double sigma = 0.7;

  const DenseDerivatives d = Assemble(&nlp, x, sigma, lambda);
  const double h = 1e-5;
  const Differenced fd = CentralDifferences(&nlp, x, h);
  const Eigen::VectorXd& grad_fd = fd.grad;
  const Eigen::MatrixXd& jac_fd = fd.jac;
  Eigen::MatrixXd hess_fd(s.n(), s.n());
  for (int i = 0; i < s.n(); ++i) {
    Eigen::VectorXd a = x, b = x;
    a[i] += h;
    b[i] -= h;
    const DenseDerivatives da = Assemble(&nlp, a, sigma, lambda);
    const DenseDerivatives db = Assemble(&nlp, b, sigma, lambda);
    // d/dx_i of the Lagrangian's gradient sigma grad f + J' lambda.
    hess_fd.col(i) = (sigma * (da.grad - db.grad) +
                      (da.jac - db.jac).transpose() * lambda) / (2 * h);
  }
  EXPECT_LT((d.grad - grad_fd).cwiseAbs().maxCoeff(), 1e-7 * (1 + grad_fd.norm()));
  EXPECT_LT((d.jac - jac_fd).cwiseAbs().maxCoeff(), 1e-7 * (1 + jac_fd.norm()));
  EXPECT_LT((d.hess - hess_fd).cwiseAbs().maxCoeff(), 1e-6 * (1 + hess_fd.norm()))
      << "max error at "
      << [&] {
           Eigen::Index r, cc;
           (d.hess - hess_fd).cwiseAbs().maxCoeff(&r, &cc);
           return std::to_string(r) + "," + std::to_string(cc);
         }();
  // Not trivially zero: the dynamics' and constraints' curvature is there.
  EXPECT_GT(d.hess.cwiseAbs().maxCoeff(), 0.1);
}

TEST(OcpIpoptDerivatives, GaussNewtonHessianIsExactForTheLinearQuadraticProblem) {
  // All residuals and constraints linear: J'J is the Lagrangian's Hessian
  // whatever the multipliers; and it must differ from it for the unicycle.
  const int N = 5;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  OcpIpoptOptions o;
  o.horizon = N;
  OcpConstraints<DoubleIntegrator> c;
  c.BoundState(0, -1.0, 1.0).Soft(1.0, 2.0);
  OcpIpopt<DoubleIntegrator> gn(DoubleIntegrator{}, c, o);
  o.hessian = OcpIpoptOptions::Hessian::kExact;
  OcpIpopt<DoubleIntegrator> exact(DoubleIntegrator{}, c, o);
  const SparseNlpStructure& s = gn.nlp().structure();
  Eigen::VectorXd x(s.n()), lambda(s.m());
  for (int i = 0; i < s.n(); ++i) x[i] = uni(rng);
  for (int j = 0; j < s.m(); ++j) lambda[j] = uni(rng);
  const DenseDerivatives a = Assemble(&gn.nlp(), x, 0.9, lambda);
  const DenseDerivatives b = Assemble(&exact.nlp(), x, 0.9, lambda);
  EXPECT_LT((a.hess - b.hess).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(a.hess.cwiseAbs().maxCoeff(), 0.5);

  OcpIpoptOptions ou;
  ou.horizon = N;
  OcpIpopt<UnicycleObstacle> ugn(UnicycleObstacle{}, UnicycleConstraints(), ou);
  ou.hessian = OcpIpoptOptions::Hessian::kExact;
  OcpIpopt<UnicycleObstacle> uex(UnicycleObstacle{}, UnicycleConstraints(), ou);
  const SparseNlpStructure& su = ugn.nlp().structure();
  Eigen::VectorXd xu(su.n()), lu(su.m());
  for (int i = 0; i < su.n(); ++i) xu[i] = uni(rng);
  for (int j = 0; j < su.m(); ++j) lu[j] = uni(rng);
  const DenseDerivatives ua = Assemble(&ugn.nlp(), xu, 1.0, lu);
  const DenseDerivatives ub = Assemble(&uex.nlp(), xu, 1.0, lu);
  EXPECT_GT((ua.hess - ub.hess).cwiseAbs().maxCoeff(), 1e-3);
}

// The condensed transcription's gradient and Jacobian against central
// differences of its own values, at a random point, with every kind of row
// (path, terminal, soft input, soft and hard state bounds). Its
// Gauss-Newton Hessian against the multiple shooting's by the chain rule:
// the condensed residuals are the multiple-shooting ones at the simulated
// states, so H = T' H_ms T, T = dw/du (the stacked states and inputs
// against the inputs) by central differences of the test's own simulation.
TEST(OcpIpoptDerivatives, CondensedDerivativesMatchDifferencesAndTheChainRule) {
  const int N = 4;
  OcpConstraints<UnicycleObstacle> c = UnicycleConstraints();
  c.BoundInput(1, -2.0, 2.0).Soft(1.0, 3.0);
  c.BoundState(2, -1.0, 1.0).Soft(2.0, 0.5).BackOff(0.1);
  c.BoundState(1, -0.5, 0.5);  // hard: a row of the condensed NLP
  OcpIpoptOptions o;
  o.horizon = N;
  o.transcription = Transcription::kCondensed;
  OcpIpopt<UnicycleObstacle> solver(UnicycleObstacle{}, c, o);
  o.transcription = Transcription::kMultipleShooting;
  OcpIpopt<UnicycleObstacle> ms(UnicycleObstacle{}, c, o);
  EXPECT_EQ(solver.state_index(1), -1);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int k = 0; k <= N; ++k) {
    const Eigen::Vector3d p(1.5 + 0.1 * k, 0.1 * uni(rng), 0.5);
    solver.SetParameter(k, p);
    ms.SetParameter(k, p);
  }
  const Eigen::Vector3d x0(0.2, -0.1, 0.3);
  std::vector<Eigen::Vector3d> guess_x(N + 1, x0);
  std::vector<Eigen::Vector2d> guess_u(N, Eigen::Vector2d::Zero());
  solver.SetInitialGuess(guess_x, guess_u);  // sets the simulation's start x0
  SparseNlp& nlp = solver.nlp();
  const SparseNlpStructure& s = nlp.structure();
  const int nu = 2 * N;
  ASSERT_GT(s.n(), nu) << "slacks expected";
  Eigen::VectorXd x(s.n()), lambda(s.m());
  for (int i = 0; i < s.n(); ++i) x[i] = i < nu ? uni(rng) : std::abs(uni(rng));
  for (int j = 0; j < s.m(); ++j) lambda[j] = uni(rng);
  const double sigma = 0.9;
  const DenseDerivatives d = Assemble(&nlp, x, sigma, lambda);

  const double h = 1e-6;
  const Differenced fd = CentralDifferences(&nlp, x, h);
  const Eigen::VectorXd& grad_fd = fd.grad;
  const Eigen::MatrixXd& jac_fd = fd.jac;
  EXPECT_LT((d.grad - grad_fd).cwiseAbs().maxCoeff(), 1e-7 * (1 + grad_fd.norm()));
  EXPECT_LT((d.jac - jac_fd).cwiseAbs().maxCoeff(), 1e-7 * (1 + jac_fd.norm()));
  // Rows: path and soft input at 4 stages, x_2 and x_1 bounds at 4, terminal.
  EXPECT_EQ(s.m(), 4 * 2 + 4 * 2 + 1);
  EXPECT_GT(d.jac.cwiseAbs().maxCoeff(), 0.1);

  // w(u): the multiple shooting's variables at the simulated states.
  const SparseNlpStructure& sm = ms.nlp().structure();
  auto stacked = [&](const Eigen::VectorXd& u) {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(sm.n());
    Eigen::Vector3d xk = x0;
    UnicycleObstacle problem;
    for (int k = 0; k <= N; ++k) {
      w.segment<3>(ms.state_index(k)) = xk;
      if (k == N) break;
      const Eigen::Vector2d uk = u.segment<2>(2 * k);
      w.segment<2>(ms.input_index(k)) = uk;
      Eigen::Vector3d next;
      problem.Dynamics(xk.data(), uk.data(), nullptr, next.data());
      xk = next;
    }
    return w;
  };
  const Eigen::VectorXd u = x.head(nu);
  Eigen::MatrixXd T(sm.n(), nu);
  for (int i = 0; i < nu; ++i) {
    Eigen::VectorXd a = u, b = u;
    a[i] += h;
    b[i] -= h;
    T.col(i) = (stacked(a) - stacked(b)) / (2 * h);
  }
  const DenseDerivatives dm =
      Assemble(&ms.nlp(), stacked(u), sigma, Eigen::VectorXd::Zero(sm.m()));
  const Eigen::MatrixXd reference = T.transpose() * dm.hess * T;
  EXPECT_LT((d.hess.topLeftCorner(nu, nu) - reference).cwiseAbs().maxCoeff(),
            1e-7 * (1 + reference.norm()));
  EXPECT_GT(reference.cwiseAbs().maxCoeff(), 0.1);
  // The slacks' block: l2 on the diagonal (sigma l2), nothing else.
  const Eigen::MatrixXd slack_block = d.hess.bottomRightCorner(s.n() - nu, s.n() - nu);
  EXPECT_EQ(d.hess.topRightCorner(nu, s.n() - nu).cwiseAbs().maxCoeff(), 0.0);
  for (int i = 0; i < slack_block.rows(); ++i) {
    const double l2 = slack_block(i, i) / sigma;
    EXPECT_TRUE(std::abs(l2 - 3.0) < 1e-12 || std::abs(l2 - 0.5) < 1e-12) << l2;
  }
}

// SecondOrderJet's functions: Hessians against central differences of
// ceres::Jet gradients (an independent first-order AD).
template <typename T>
T MixedFunction(const T* x) {
  using std::atan2;
  using std::cos;
  using std::exp;
  using std::log;
  using std::pow;
  using std::sin;
  using std::sqrt;
  using std::tanh;
  return sin(x[0]) * cos(x[1]) + exp(0.3 * x[0]) / (2.0 + x[1] * x[1]) +
         log(3.0 + x[0] * x[1]) * sqrt(4.0 + x[1]) + atan2(x[1], 1.5 + x[0]) +
         pow(2.0 + x[0], 1.7) - tanh(x[0] - x[1]) + T(2.0) / (3.0 - x[0]);
}

// The Hessian of f at x by central differences of its ceres::Jet gradient.
template <int N, class F>
Eigen::Matrix<double, N, N> DifferencedJetHessian(F f, const Eigen::Matrix<double, N, 1>& x) {
  using J = ceres::Jet<double, N>;
  auto gradient = [&f](const Eigen::Matrix<double, N, 1>& at) {
    J xj[N];
    for (int i = 0; i < N; ++i) xj[i] = J(at[i], i);
    return Eigen::Matrix<double, N, 1>(f(static_cast<const J*>(xj)).v);
  };
  Eigen::Matrix<double, N, N> fd;
  const double step = 1e-6;
  for (int i = 0; i < N; ++i) {
    Eigen::Matrix<double, N, 1> a = x, b = x;
    a[i] += step;
    b[i] -= step;
    fd.col(i) = (gradient(a) - gradient(b)) / (2 * step);
  }
  return fd;
}

TEST(OcpIpoptDerivatives, SecondOrderJetMatchesDifferencesOfFirstOrderJets) {
  const Eigen::Vector2d x(0.3, -0.4);
  SecondOrderJet<2> xs[2] = {SecondOrderJet<2>(x[0], 0), SecondOrderJet<2>(x[1], 1)};
  const SecondOrderJet<2> y = MixedFunction(xs);
  using J = ceres::Jet<double, 2>;
  J xj[2] = {J(x[0], 0), J(x[1], 1)};
  const J yj = MixedFunction(xj);
  EXPECT_NEAR(y.a, yj.a, 1e-14);
  EXPECT_LT((y.v - yj.v).norm(), 1e-13);
  const Eigen::Matrix2d fd =
      DifferencedJetHessian<2>([](const auto* at) { return MixedFunction(at); }, x);
  const Eigen::Matrix2d H = y.hessian();
  EXPECT_LT((H - fd).cwiseAbs().maxCoeff(), 1e-8) << H << "\n" << fd;
}

// The packed Hessian is the lower triangle row by row (the order of
// Ipopt's Hessian values, which ExactHessian copies as it is): with three
// inputs, entry by entry against central differences of ceres::Jet
// gradients. (Column by column would put (2, 0) second.)
TEST(OcpIpoptDerivatives, SecondOrderJetPacksTheLowerTriangleRowByRow) {
  auto f = [](const auto* x) {
    using std::exp;
    using std::sin;
    return sin(x[0]) * x[2] * x[2] + x[1] * x[2] * exp(0.5 * x[0]) + x[0] * x[1] * x[1];
  };
  const Eigen::Vector3d x(0.4, -0.7, 1.3);
  SecondOrderJet<3> xs[3] = {SecondOrderJet<3>(x[0], 0), SecondOrderJet<3>(x[1], 1),
                             SecondOrderJet<3>(x[2], 2)};
  const SecondOrderJet<3> y = f(static_cast<const SecondOrderJet<3>*>(xs));
  const Eigen::Matrix3d fd = DifferencedJetHessian<3>(f, x);
  const int rows[6] = {0, 1, 1, 2, 2, 2}, cols[6] = {0, 0, 1, 0, 1, 2};
  ASSERT_EQ(y.h.size(), 6);
  for (int p = 0; p < 6; ++p) {
    EXPECT_NEAR(y.h[p], fd(rows[p], cols[p]), 1e-8) << "packed entry " << p;
  }
}

// ---------------------------------------------------------------------------
// (e) Bad set-up throws, naming the field; a bad measurement is a status.

template <class F>
std::string ThrownMessage(F f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(nothing thrown)";
}

TEST(OcpIpoptSetUp, BadSetUpThrowsNamingTheField) {
  OcpIpoptOptions o;
  OcpConstraints<DoubleIntegrator> crossed;
  crossed.BoundInput(0, 1.0, -1.0);
  EXPECT_THROW((OcpIpopt<DoubleIntegrator>(DoubleIntegrator{}, crossed, o)),
               std::invalid_argument);
  EXPECT_NE(ThrownMessage([&] { OcpIpopt<DoubleIntegrator> s(DoubleIntegrator{}, crossed, o); })
                .find("input bound 0"),
            std::string::npos);
  OcpConstraints<DoubleIntegrator> backed;
  backed.BoundState(1, -1.0, 1.0).BackOff(1.5);  // lo + m > hi - m
  EXPECT_NE(ThrownMessage([&] { OcpIpopt<DoubleIntegrator> s(DoubleIntegrator{}, backed, o); })
                .find("state bound 1"),
            std::string::npos);

  OcpConstraints<DoubleIntegrator> c;
  OcpIpoptOptions zero;
  zero.horizon = 0;
  EXPECT_THROW((OcpIpopt<DoubleIntegrator>(DoubleIntegrator{}, c, zero)), std::invalid_argument);
  EXPECT_NE(ThrownMessage([&] { OcpIpopt<DoubleIntegrator> s(DoubleIntegrator{}, c, zero); })
                .find("horizon"),
            std::string::npos);
  OcpIpoptOptions bad_tol;
  bad_tol.ipopt.tolerance = -1.0;
  EXPECT_NE(ThrownMessage([&] { OcpIpopt<DoubleIntegrator> s(DoubleIntegrator{}, c, bad_tol); })
                .find("ipopt.tolerance"),
            std::string::npos);

  o.horizon = 5;
  OcpIpopt<DoubleIntegrator> solver(DoubleIntegrator{}, c, o);
  const OcpTraits<DoubleIntegrator>::Parameter p = OcpTraits<DoubleIntegrator>::Parameter::Zero();
  EXPECT_NO_THROW(solver.SetParameter(0, p));
  EXPECT_NO_THROW(solver.SetParameter(5, p));
  EXPECT_THROW(solver.SetParameter(6, p), std::out_of_range);
  EXPECT_THROW(solver.SetParameter(-1, p), std::out_of_range);
  EXPECT_NE(ThrownMessage([&] { solver.SetParameter(6, p); }).find("stage 6"), std::string::npos);
  EXPECT_THROW(solver.SetInitialGuess(std::vector<Eigen::Vector2d>(5),
                                      std::vector<Eigen::Matrix<double, 1, 1>>(5)),
               std::invalid_argument);
  EXPECT_THROW(solver.state(6), std::out_of_range);
  EXPECT_THROW(solver.input(5), std::out_of_range);

  OcpSummary s;
  EXPECT_NO_THROW(s = solver.Solve(Eigen::Vector2d(NAN, 0.0)));
  EXPECT_EQ(s.status, Status::kInvalidInput);

  OcpIpoptOptions condensed_exact;
  condensed_exact.transcription = OcpIpoptOptions::Transcription::kCondensed;
  condensed_exact.hessian = OcpIpoptOptions::Hessian::kExact;
  EXPECT_NE(ThrownMessage([&] {
              OcpIpopt<DoubleIntegrator> s(DoubleIntegrator{}, c, condensed_exact);
            }).find("kExact needs transcription kMultipleShooting"),
            std::string::npos);
}

TEST(OcpIpoptSetUp, ColdStartSimulatesAndUsesTheUsersGuess) {
  const int N = 5;
  OcpIpoptOptions o;
  o.horizon = N;
  o.ipopt.max_iterations = 0;  // return the start
  OcpConstraints<DoubleIntegrator> c;
  OcpIpopt<DoubleIntegrator> solver(DoubleIntegrator{}, c, o);
  const OcpSummary s = solver.Solve(Eigen::Vector2d(0.2, 1.0));
  EXPECT_EQ(s.status, Status::kMaxIterations) << s.BriefReport();
  for (int k = 0; k <= N; ++k) {
    // u = 0: constant velocity from the measurement.
    EXPECT_NEAR(solver.state(k)[0], 0.2 + 0.1 * k, 1e-12) << k;
    EXPECT_NEAR(solver.state(k)[1], 1.0, 1e-12) << k;
  }
  std::vector<Eigen::Vector2d> x(N + 1, Eigen::Vector2d(0.5, -0.5));
  std::vector<Eigen::Matrix<double, 1, 1>> u(N, Eigen::Matrix<double, 1, 1>(0.25));
  solver.SetInitialGuess(x, u);
  EXPECT_EQ(solver.state(3), x[3]);
  EXPECT_EQ(solver.input(2), u[2]);
}

// The double integrator with its Jacobians by hand (so a pass with
// derivatives calls DynamicsJacobian, one without calls Dynamics on
// doubles), logging each call: its kind and its (x, u).
struct CountedDoubleIntegrator : DoubleIntegrator {
  struct Call {
    bool jacobian;
    double x0, x1, u;
  };
  struct Calls {
    int values = 0, jacobians = 0;
    std::vector<Call> log;
  };
  std::shared_ptr<Calls> calls = std::make_shared<Calls>();
  template <typename T>
  bool Dynamics(const T* x, const T* u, const double* p, T* x_next) const {
    if constexpr (std::is_same_v<T, double>) {
      ++calls->values;
      calls->log.push_back({false, x[0], x[1], u[0]});
    }
    return DoubleIntegrator::Dynamics(x, u, p, x_next);
  }
  bool DynamicsJacobian(const double* x, const double* u, const double* p, double* x_next,
                        double* A, double* B) const {
    ++calls->jacobians;
    calls->log.push_back({true, x[0], x[1], u[0]});
    DoubleIntegrator::Dynamics(x, u, p, x_next);
    Eigen::Map<Eigen::Matrix2d>(A) << 1.0, kDt, 0.0, 1.0;
    Eigen::Map<Eigen::Vector2d>(B) << 0.5 * kDt * kDt, kDt;
    return true;
  }
};

// The log cut into passes of N calls, each of one kind. Fails if two
// passes in a row are at the same point unless the first has values only
// and the second Jacobians (a cache hit would have served anything else).
void ExpectNoPassRepeated(const std::vector<CountedDoubleIntegrator::Call>& log, int N) {
  ASSERT_EQ(log.size() % N, 0u);
  auto same_point = [&](size_t a, size_t b) {
    for (int k = 0; k < N; ++k) {
      const auto &p = log[a + k], &q = log[b + k];
      if (p.x0 != q.x0 || p.x1 != q.x1 || p.u != q.u) return false;
    }
    return true;
  };
  for (size_t i = 0; i < log.size(); i += N) {
    for (int k = 1; k < N; ++k) ASSERT_EQ(log[i + k].jacobian, log[i].jacobian) << "pass " << i / N;
    if (i == 0 || !same_point(i - N, i)) continue;
    EXPECT_TRUE(!log[i - N].jacobian && log[i].jacobian)
        << "pass " << i / N << " repeats the point of the pass before it";
  }
}

// A closed-loop step (Solve, ShiftWarmStart, input(0)) evaluates the model
// in the passes its Summary counts (N calls each) and nowhere else, and no
// pass repeats the point of the one before: the condensed solve reads its
// states from its last pass and its shift x_1 from it, and the shifted
// states are simulated only when state() asks (multiple shooting's shift
// predicts x_N: one call). The first condensed step starts cold (its
// pass is the solve's; multiple shooting starts from a guess, for its cold
// start simulates its states outside the NLP's passes). The states read
// are the simulation of the inputs from the
// measurement, by the test's own loop. No bounds: Ipopt moves a solution
// that lies beyond a bound it has relaxed (bound_relax_factor) back onto
// it, and the condensed states of those inputs are then a new pass.
TEST(OcpIpoptSetUp, AStepEvaluatesTheModelOnlyInItsCountedPasses) {
  for (Transcription t : kTranscriptions) {
    SCOPED_TRACE(Name(t));
    const int N = 8;
    OcpIpoptOptions o;
    o.horizon = N;
    o.transcription = t;
    const OcpConstraints<CountedDoubleIntegrator> c;
    const CountedDoubleIntegrator problem;
    OcpIpopt<CountedDoubleIntegrator> solver(problem, c, o);
    CountedDoubleIntegrator::Calls& calls = *problem.calls;
    // Multiple shooting's states meet the dynamics to Ipopt's tolerance.
    const double tol = t == Transcription::kCondensed ? 1e-14 : 1e-7;
    Eigen::Vector2d x0(0.0, 0.0);
    if (t == Transcription::kMultipleShooting) {
      solver.SetInitialGuess(
          std::vector<Eigen::Vector2d>(N + 1, x0),
          std::vector<Eigen::Matrix<double, 1, 1>>(N, Eigen::Matrix<double, 1, 1>(0.1)));
    }
    for (int step = 0; step < 4; ++step) {
      SCOPED_TRACE(step);
      calls = {};
      const OcpSummary s = solver.Solve(x0);
      ASSERT_EQ(s.status, Status::kConverged) << s.BriefReport();
      EXPECT_EQ(calls.values + calls.jacobians, N * s.evaluations);
      ExpectNoPassRepeated(calls.log, N);
      Eigen::Vector2d x = x0;
      for (int k = 0; k < N; ++k) {
        EXPECT_LT((solver.state(k) - x).norm(), tol) << k;
        Eigen::Vector2d next;
        DoubleIntegrator().Dynamics(x.data(), solver.input(k).data(), nullptr, next.data());
        x = next;
      }
      const Eigen::Vector2d predicted = solver.state(1);
      calls = {};
      solver.ShiftWarmStart();
      const double u0 = solver.input(0)[0];
      EXPECT_EQ(calls.values, t == Transcription::kCondensed ? 0 : 1);
      EXPECT_EQ(calls.jacobians, 0);
      calls = {};
      EXPECT_LT((solver.state(0) - predicted).norm(), 1e-14);
      EXPECT_EQ(calls.values, t == Transcription::kCondensed ? N : 0);
      Eigen::Vector2d second;
      DoubleIntegrator().Dynamics(predicted.data(), &u0, nullptr, second.data());
      EXPECT_LT((solver.state(1) - second).norm(), tol);
      EXPECT_EQ(calls.values, t == Transcription::kCondensed ? N : 0) << "simulated once";
      x0 = predicted;
    }
  }
}

// OcpIpoptOptions::dynamics_multipliers false: the same condensed solves
// without the adjoint recursion's Jacobians where they cost a pass (where
// Ipopt moved its solution back onto an active bound, off its last
// evaluated point; the states then take a pass of values instead), the
// bounds' multipliers the same, the dynamics' zero. Four warm-started
// steps of a loop.
TEST(OcpIpoptSetUp, CondensedWithoutDynamicsMultipliersSkipsTheAdjointPass) {
  const int N = 8;
  OcpIpoptOptions o;
  o.horizon = N;
  o.transcription = Transcription::kCondensed;
  OcpConstraints<CountedDoubleIntegrator> c;
  c.BoundInput(0, -0.5, 0.5);
  const CountedDoubleIntegrator counted_with, counted_without;
  OcpIpopt<CountedDoubleIntegrator> with(counted_with, c, o);
  o.dynamics_multipliers = false;
  OcpIpopt<CountedDoubleIntegrator> without(counted_without, c, o);
  Eigen::Vector2d x0 = Eigen::Vector2d::Zero();
  int saved = 0;
  for (int step = 0; step < 4; ++step) {
    SCOPED_TRACE(step);
    *counted_with.calls = {};
    *counted_without.calls = {};
    const OcpSummary a = with.Solve(x0);
    const OcpSummary b = without.Solve(x0);
    ASSERT_EQ(a.status, Status::kConverged) << a.BriefReport();
    ASSERT_EQ(b.status, Status::kConverged) << b.BriefReport();
    const int jacobian_passes_a = counted_with.calls->jacobians / N;
    const int jacobian_passes_b = counted_without.calls->jacobians / N;
    EXPECT_LE(jacobian_passes_b, jacobian_passes_a);
    EXPECT_LE(b.evaluations, a.evaluations);
    saved += jacobian_passes_a - jacobian_passes_b;
    EXPECT_GT(std::abs(with.input_bound_multiplier(0)[0]), 1e-3) << "the bound is active";
    for (int k = 0; k < N; ++k) {
      EXPECT_EQ(without.input(k), with.input(k)) << k;
      EXPECT_EQ(without.input_bound_multiplier(k), with.input_bound_multiplier(k)) << k;
      EXPECT_EQ(without.dynamics_multiplier(k), Eigen::Vector2d::Zero()) << k;
    }
    EXPECT_GT(with.dynamics_multiplier(1).norm(), 1e-3);
    x0 = with.state(1);
    with.ShiftWarmStart();
    without.ShiftWarmStart();
  }
  EXPECT_GT(saved, 0);
}

// DoubleIntegrator's stages without a terminal residual (kNrN = 0).
struct TerminalFreeDoubleIntegrator {
  static constexpr int kNx = 2, kNu = 1, kNr = 3;
  template <typename T>
  bool Dynamics(const T* x, const T* u, const double* p, T* x_next) const {
    return DoubleIntegrator{}.Dynamics(x, u, p, x_next);
  }
  template <typename T>
  bool Residual(const T* x, const T* u, const double* p, T* r) const {
    return DoubleIntegrator{}.Residual(x, u, p, r);
  }
};

// The shortest horizon (N = 1) and a problem without a terminal residual,
// by both transcriptions, against the dense KKT solve: states, inputs, the
// dynamics' multipliers and the cost.
template <class Problem>
void ExpectTheDenseKktSolution(Transcription t, int N, double terminal) {
  SCOPED_TRACE(std::string(Name(t)) + ", N = " + std::to_string(N) +
               ", terminal weight " + std::to_string(terminal));
  OcpIpoptOptions o;
  o.horizon = N;
  o.ipopt = TightIpopt();
  o.transcription = t;
  OcpIpopt<Problem> solver(Problem{}, OcpConstraints<Problem>{}, o);
  const Eigen::Vector2d x0(-0.5, 0.2);
  const OcpSummary s = solver.Solve(x0);
  ASSERT_EQ(s.status, Status::kConverged) << s.BriefReport();
  const DenseQp qp = SolveDoubleIntegratorQp(x0, {}, {}, N, terminal);
  double cost = 0.0;
  for (int k = 0; k <= N; ++k) {
    EXPECT_LT((solver.state(k) - qp.W.segment<2>(2 * k)).norm(), 1e-7) << k;
    EXPECT_LT((solver.dynamics_multiplier(k) - (k == 0 ? -1.0 : 1.0) * qp.nu.segment<2>(2 * k))
                  .norm(),
              1e-6)
        << k;
  }
  for (int k = 0; k < N; ++k) {
    EXPECT_NEAR(solver.input(k)[0], qp.W[2 * (N + 1) + k], 1e-7) << k;
    const Eigen::Vector2d x = qp.W.segment<2>(2 * k);
    const double u = qp.W[2 * (N + 1) + k];
    cost += 0.5 * ((x[0] - 1) * (x[0] - 1) + 0.09 * x[1] * x[1] + 0.01 * u * u);
  }
  const Eigen::Vector2d xN = qp.W.segment<2>(2 * N);
  cost += 0.5 * terminal * terminal * ((xN[0] - 1) * (xN[0] - 1) + xN[1] * xN[1]);
  EXPECT_NEAR(s.cost, cost, 1e-8 * cost);
  EXPECT_GT(qp.nu.head<2>().norm(), 0.01);
}

TEST(OcpIpoptLinearQuadratic, ShortAndTerminalFreeProblemsMatchTheDenseKktSolve) {
  for (Transcription t : kTranscriptions) {
    for (int N : {1, 3}) {
      ExpectTheDenseKktSolution<DoubleIntegrator>(t, N, 3.0);
      ExpectTheDenseKktSolution<TerminalFreeDoubleIntegrator>(t, N, 0.0);
    }
  }
}

// A model that fails in the middle of the condensed simulation (here past
// x = 0.55, which the cold start u = 0 from x0 = (0, 1) reaches at stage
// 6): the solve returns a failure status and no throw, and the states
// keep the cold start, simulated up to the failure and the last one
// repeated after it.
struct WalledDoubleIntegrator : DoubleIntegrator {
  template <typename T>
  bool Dynamics(const T* x, const T* u, const double* p, T* x_next) const {
    if (x[0] > 0.55) return false;
    return DoubleIntegrator::Dynamics(x, u, p, x_next);
  }
};

TEST(OcpIpoptSetUp, AModelFailingMidSimulationFailsTheCondensedSolveSafely) {
  const int N = 10;
  OcpIpoptOptions o;
  o.horizon = N;
  o.transcription = Transcription::kCondensed;
  OcpIpopt<WalledDoubleIntegrator> solver(WalledDoubleIntegrator{},
                                          OcpConstraints<WalledDoubleIntegrator>{}, o);
  OcpSummary s;
  EXPECT_NO_THROW(s = solver.Solve(Eigen::Vector2d(0.0, 1.0)));
  EXPECT_TRUE(IsFailure(s.status)) << s.BriefReport();
  EXPECT_GT(std::string(s.message).size(), 0u);
  for (int k = 0; k <= N; ++k) {
    const int reached = std::min(k, 6);  // x_6 = (0.6, 1) cannot be propagated
    EXPECT_NEAR(solver.state(k)[0], 0.1 * reached, 1e-12) << k;
    EXPECT_NEAR(solver.state(k)[1], 1.0, 1e-12) << k;
  }
  for (int k = 0; k < N; ++k) EXPECT_EQ(solver.input(k)[0], 0.0) << k;
}

// The double integrator whose model fails at stages where p[0] > 0.
struct SwitchedDoubleIntegrator : DoubleIntegrator {
  static constexpr int kNp = 1;
  template <typename T>
  bool Dynamics(const T* x, const T* u, const double* p, T* x_next) const {
    if (p[0] > 0.0) return false;
    return DoubleIntegrator::Dynamics(x, u, p, x_next);
  }
};

// After a shift, a condensed solve that fails (the model fails from stage
// 3 on) leaves the shifted inputs, with the states simulated from that
// solve's x0 up to the failure and the last one repeated, whether or not
// state() was read between the shift and the solve.
TEST(OcpIpoptSetUp, AfterAShiftAFailedCondensedSolveKeepsItsStartFromItsX0) {
  const int N = 6;
  OcpIpoptOptions o;
  o.horizon = N;
  o.transcription = Transcription::kCondensed;
  using P = SwitchedDoubleIntegrator;
  OcpIpopt<P> read(P{}, OcpConstraints<P>{}, o), unread(P{}, OcpConstraints<P>{}, o);
  const Eigen::Vector2d x0(0.0, 0.0), x1(0.05, 0.3);
  for (OcpIpopt<P>* s : {&read, &unread}) {
    ASSERT_EQ(s->Solve(x0).status, Status::kConverged);
    s->ShiftWarmStart();
  }
  const Eigen::Vector2d predicted = read.state(0);  // read: simulated now
  EXPECT_GT((predicted - x1).norm(), 0.01);
  for (OcpIpopt<P>* s : {&read, &unread}) {
    for (int k = 3; k <= N; ++k) s->SetParameter(k, Eigen::Matrix<double, 1, 1>(1.0));
    EXPECT_TRUE(IsFailure(s->Solve(x1).status));
  }
  Eigen::Vector2d x = x1;
  for (int k = 0; k <= N; ++k) {
    EXPECT_LT((read.state(k) - x).norm(), 1e-14) << k;
    EXPECT_LT((unread.state(k) - x).norm(), 1e-14) << k;
    if (k < 3) {
      Eigen::Vector2d next;
      DoubleIntegrator().Dynamics(x.data(), read.input(k).data(), nullptr, next.data());
      x = next;
    }
  }
  for (int k = 0; k < N; ++k) EXPECT_EQ(read.input(k), unread.input(k)) << k;
}

}  // namespace
}  // namespace nmpc
