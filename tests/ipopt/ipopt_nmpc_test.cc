#include "nmpc/ipopt/ipopt_nmpc.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <gtest/gtest.h>

#include "common/quadratic_problem.h"
#include "nmpc/control/gauss_newton_nmpc.h"
#include "nmpc/sim/gp_training.h"
#include "nmpc/sim/paper_scenario.h"

namespace nmpc {
namespace {

const TwoLinkArm kNominal(TwoLinkArmParameters().Scaled(0.2));

ReferencePreview<TwoLinkArm> Preview(double t) {
  ReferencePreview<TwoLinkArm> preview(11);
  for (int j = 0; j <= 10; ++j) preview[j] = PaperReference().Sample(t + 0.01 * j);
  return preview;
}

TEST(IpoptNmpc, ReachesTheGaussNewtonSolutionWithoutLimits) {
  for (double limit : {double(INFINITY), 1000.0}) {  // no limits; limits never active
    IpoptNmpcOptions o;
    if (std::isfinite(limit)) o.torque_limit = Eigen::Vector2d(limit, limit);
    IpoptNmpc<TwoLinkArm> ipopt(kNominal, o);
    GaussNewtonNmpc<TwoLinkArm> gn(kNominal, GaussNewtonNmpcOptions{});
    const Eigen::Vector4d x(0.6, -0.1, 0.4, 0.2);
    const auto preview = Preview(1.5);
    Eigen::Vector2d a, b;
    const StepSummary s = ipopt.Step(x, preview, &a);
    ASSERT_EQ(s.status, Status::kConverged) << s.message;
    const StepSummary sg = gn.Step(x, preview, &b);
    ASSERT_EQ(sg.status, Status::kConverged);
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-5) << a.transpose() << " vs " << b.transpose();
    EXPECT_NEAR(s.cost, sg.cost, 1e-8 * sg.cost);
  }
}

TEST(IpoptNmpc, ClosedLoopMatchesTheGaussNewtonNmpc) {
  ClosedLoopOptions<TwoLinkArm> lo = PaperLoopOptions();
  lo.steps = 300;
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), lo);
  IpoptNmpc<TwoLinkArm> ipopt(kNominal, IpoptNmpcOptions{});
  GaussNewtonNmpc<TwoLinkArm> gn(kNominal, GaussNewtonNmpcOptions{});
  const Eigen::Vector2d a = loop.Run(&gn).rmse;
  const auto& run = loop.Run(&ipopt);
  EXPECT_EQ(run.failures, 0);
  EXPECT_LT((run.rmse - a).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(IpoptNmpc, TorqueLimitsHoldAndTheSolutionSatisfiesKkt) {
  IpoptNmpcOptions o;
  o.torque_limit = Eigen::Vector2d(25.0, 7.0);
  IpoptNmpc<TwoLinkArm> ipopt(kNominal, o);
  ClosedLoopOptions<TwoLinkArm> lo = PaperLoopOptions();
  lo.steps = 100;  // the initial transient, where the limits are active
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), lo);
  const auto& run = loop.Run(&ipopt);
  EXPECT_EQ(run.failures, 0);
  EXPECT_LE(run.max_abs_tau[0], 25.0);
  EXPECT_LE(run.max_abs_tau[1], 7.0);
  EXPECT_GE(run.max_abs_tau[1], 7.0 - 1e-6);  // the limit is reached
  // KKT on a recorded problem, the first state (limits active): the
  // controller's first torque, and the bound-constrained first-order
  // conditions of the same problem solved with the solver directly.
  IpoptNmpc<TwoLinkArm> fresh(kNominal, o);
  const Eigen::Vector4d x = lo.x0;
  const auto preview = Preview(0.0);
  Eigen::Vector2d tau;
  ASSERT_EQ(fresh.Step(x, preview, &tau).status, Status::kConverged);
  TrackingResidual<TwoLinkArm> res(kNominal, 10, o.discretization, o.weights);
  class Problem : public BoxConstrainedProblem {
   public:
    Problem(TrackingResidual<TwoLinkArm>* r, const Eigen::Vector4d& x,
            const ReferencePreview<TwoLinkArm>& p)
        : r_(r), x_(x), p_(p) {}
    bool Evaluate(const Eigen::VectorXd& U, double* f, Eigen::VectorXd* g,
                  Eigen::MatrixXd* H) override {
      Eigen::VectorXd r(80);
      Eigen::MatrixXd J(80, 20);
      if (!r_->Evaluate(x_, Eigen::Vector2d::Zero(), p_, U, &r, &J)) return false;
      *f = r.squaredNorm();
      if (g) *g = 2 * J.transpose() * r;
      if (H) *H = 2 * J.transpose() * J;
      return true;
    }
    TrackingResidual<TwoLinkArm>* r_;
    Eigen::Vector4d x_;
    ReferencePreview<TwoLinkArm> p_;
  } problem(&res, x, preview);
  IpoptSolver solver(20, o.ipopt);
  const Eigen::VectorXd hi = o.torque_limit.replicate(10, 1), lo_b = -hi;
  Eigen::VectorXd U = Eigen::VectorXd::Zero(20);
  ASSERT_EQ(solver.Solve(&problem, lo_b, hi, &U).status, Status::kConverged);
  EXPECT_LT((U.head<2>() - tau).cwiseAbs().maxCoeff(), 1e-5);
  double f;
  Eigen::VectorXd g(20);
  ASSERT_TRUE(problem.Evaluate(U, &f, &g, nullptr));
  int active = 0;
  const double scale = std::max(1.0, g.cwiseAbs().maxCoeff());
  for (int i = 0; i < 20; ++i) {
    const double tol = 1e-4;
    if (U[i] >= hi[i] - 1e-6) {
      EXPECT_LE(g[i], tol * scale) << i;  // at the upper bound the cost must want more
      ++active;
    } else if (U[i] <= lo_b[i] + 1e-6) {
      EXPECT_GE(g[i], -tol * scale) << i;
      ++active;
    } else {
      EXPECT_LT(std::abs(g[i]), 1e-3) << "interior " << i << " U " << U[i];
    }
  }
  EXPECT_GT(active, 0);
}

// The arm with a switch that makes its dynamics fail (an injected model fault).
struct FaultyArm : TwoLinkArm {
  bool* fail;
  explicit FaultyArm(bool* f) : TwoLinkArm(TwoLinkArmParameters().Scaled(0.2)), fail(f) {}
  template <typename T>
  bool operator()(const T* x, const T* u, T* xdot) const {
    return !*fail && TwoLinkArm::operator()(x, u, xdot);
  }
};

TEST(IpoptNmpc, FailuresGiveTheDocumentedStatusAndAFallbackWithinLimits) {
  bool fail = false;
  IpoptNmpcOptions o;
  o.torque_limit = Eigen::Vector2d(25.0, 7.0);
  IpoptNmpc<FaultyArm> c(FaultyArm(&fail), o);
  const Eigen::Vector4d x(0.3, 0.1, 0.0, 0.0);
  ReferencePreview<FaultyArm> preview(11);
  for (int j = 0; j <= 10; ++j) {
    const auto r = PaperReference().Sample(0.01 * j);
    preview[j].q = r.q;
    preview[j].dq = r.dq;
    preview[j].ddq = r.ddq;
  }
  Eigen::Vector2d tau;
  ASSERT_FALSE(IsFailure(c.Step(x, preview, &tau).status));
  const Eigen::Vector2d expected = c.warm_start().head<2>();  // the shifted plan's first torque
  fail = true;
  const StepSummary s = c.Step(x, preview, &tau);
  EXPECT_EQ(s.status, Status::kModelFailure) << s.message;
  EXPECT_EQ(tau, expected.cwiseMax(-o.torque_limit).cwiseMin(o.torque_limit));
  // Without a previous plan: gravity compensation, clipped.
  const StepSummary s2 = c.Step(x, preview, &tau);
  EXPECT_TRUE(IsFailure(s2.status));
  const Eigen::Vector2d g = FaultyArm(&fail).Gravity(Eigen::Vector2d(x.head<2>()));
  EXPECT_EQ(tau, g.cwiseMax(-o.torque_limit).cwiseMin(o.torque_limit));
  // A non-finite state.
  fail = false;
  Eigen::Vector4d bad = x;
  bad[1] = NAN;
  EXPECT_EQ(c.Step(bad, preview, &tau).status, Status::kInvalidInput);
  EXPECT_TRUE(tau.allFinite());
}

TEST(IpoptNmpc, ProjectedGaussNewtonReachesTheIpoptSolutionWithLimits) {
  // The box-constrained Gauss-Newton NMPC and Ipopt solve the same problem:
  // the same closed loop through the initial transient, where limits bind.
  ClosedLoopOptions<TwoLinkArm> lo = ScenarioLoopOptions("torque_limited");
  lo.steps = 150;
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), lo);
  IpoptNmpcOptions io;
  io.torque_limit = TorqueLimits();
  GaussNewtonNmpcOptions go;
  go.torque_limit = TorqueLimits();
  IpoptNmpc<TwoLinkArm> ipopt(kNominal, io);
  GaussNewtonNmpc<TwoLinkArm> gn(kNominal, go);
  const auto a = loop.Run(&ipopt);
  const auto& b = loop.Run(&gn);
  EXPECT_EQ(b.failures, 0);
  EXPECT_LE(b.max_abs_tau[0], 25.0);
  EXPECT_LE(b.max_abs_tau[1], 7.0);
  EXPECT_GE(b.max_abs_tau[1], 7.0 - 1e-9);  // binding
  double worst = 0.0;
  for (size_t k = 0; k < b.steps.size(); ++k) {
    worst = std::max(worst, (a.steps[k].tau - b.steps[k].tau).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-4);
}

TEST(IpoptNmpc, IterationCapGivesMaxIterationsAndAUsableTorque) {
  IpoptNmpcOptions o;
  o.ipopt.max_iterations = 1;
  o.torque_limit = Eigen::Vector2d(25.0, 7.0);
  IpoptNmpc<TwoLinkArm> c(kNominal, o);
  Eigen::Vector2d tau;
  const StepSummary s = c.Step(PaperLoopOptions().x0, Preview(0.0), &tau);
  EXPECT_EQ(s.status, Status::kMaxIterations) << s.message;
  EXPECT_TRUE(tau.allFinite());
  EXPECT_LE(tau.cwiseAbs().maxCoeff(), 25.0);
  EXPECT_LE(std::abs(tau[1]), 7.0);
}

TEST(IpoptNmpc, TinyCpuTimeGivesAStatusAndABoundedTorqueInTheLoop) {
  // A CPU-time cap of 1 ns through a whole closed loop: the steps report
  // the cap (or a failure), and every step, whatever its status, commands a
  // finite torque within the limits; the loop runs to the end. Ipopt reads
  // the process's CPU time, whose clock is coarse (the kernel's tick): a
  // solve that ends before it ticks never sees the cap and may converge.
  // Measured before IpoptOptions::cost_resolution existed: 7 of 200 runs of
  // this loop had one such step (when the test required all 50 capped, it
  // failed so). So most steps, not all, must report it. The stop at the
  // cost's resolution is off: Ipopt's own stops only.
  IpoptNmpcOptions o;
  o.ipopt.max_cpu_time = 1e-9;
  o.ipopt.cost_resolution = 0.0;
  o.torque_limit = TorqueLimits();
  IpoptNmpc<TwoLinkArm> c(kNominal, o);
  ClosedLoopOptions<TwoLinkArm> lo = ScenarioLoopOptions("torque_limited");
  lo.steps = 50;
  ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), PaperReference(), lo);
  const auto& run = loop.Run(&c);
  ASSERT_EQ(run.steps.size(), 50u);
  EXPECT_FALSE(run.plant_diverged);
  int capped = 0;
  for (const auto& s : run.steps) {
    if (s.summary.status != Status::kConverged) ++capped;
    EXPECT_TRUE(s.tau.allFinite());
    EXPECT_LE(std::abs(s.tau[0]), 25.0);
    EXPECT_LE(std::abs(s.tau[1]), 7.0);
  }
  EXPECT_GE(capped, 45);
}

TEST(IpoptNmpc, LimitedMemoryHessianAlsoConverges) {
  IpoptNmpcOptions o;
  o.ipopt.hessian = "limited-memory";
  o.ipopt.max_iterations = 500;
  // About 40 iterations from a cold start: 0.08 s in Release, over the
  // 1 s default cap under AddressSanitizer. This test is about convergence.
  o.ipopt.max_cpu_time = 60.0;
  IpoptNmpc<TwoLinkArm> c(kNominal, o);
  GaussNewtonNmpc<TwoLinkArm> gn(kNominal, GaussNewtonNmpcOptions{});
  Eigen::Vector2d a, b;
  const Eigen::Vector4d x(0.6, -0.1, 0.4, 0.2);
  const StepSummary s = c.Step(x, Preview(1.5), &a);
  ASSERT_EQ(s.status, Status::kConverged) << s.message;
  std::printf("L-BFGS: %d Ipopt iterations\n", s.ipopt_iterations);
  gn.Step(x, Preview(1.5), &b);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-3);
}

// With a GP forward correction IpoptNmpc adds Ipopt's acceptable_iter 1 and
// watchdog_shortened_iter_trigger 1 itself (IpoptOptionsForPrediction), so
// that a library user gets what nmpc_compare's gp_ipopt_nmpc gets. Checked
// by what they do: against the same controller with Ipopt's own defaults
// for the two named (15 and 10, which the user's options then keep), fewer
// Ipopt iterations and the same closed loop.
TEST(IpoptNmpc, AForwardCorrectionGetsTheNoiseTuningUnlessTheOptionsNameIt) {
  ExcitationOptions e;
  e.steps = 300;
  const ArmGpModels gps =
      TrainArmGps(CollectArmTrainingData(TwoLinkArm(), kNominal, e), PaperGpOptions());
  IpoptNmpcOptions tuned;
  IpoptNmpcOptions untuned;
  untuned.ipopt.integer_options["acceptable_iter"] = 15;
  untuned.ipopt.integer_options["watchdog_shortened_iter_trigger"] = 10;
  IpoptNmpc<TwoLinkArm> a(kNominal, tuned, gps.ForwardCorrection());
  IpoptNmpc<TwoLinkArm> b(kNominal, untuned, gps.ForwardCorrection());
  ClosedLoopOptions<TwoLinkArm> lo = PaperLoopOptions();
  lo.steps = 300;
  ClosedLoop<TwoLinkArm> loop_a(TwoLinkArm(), PaperReference(), lo);
  ClosedLoop<TwoLinkArm> loop_b(TwoLinkArm(), PaperReference(), lo);
  const auto& ra = loop_a.Run(&a);
  const auto& rb = loop_b.Run(&b);
  std::printf("Ipopt iterations a step: %.3f tuned, %.3f with Ipopt's defaults\n",
              ra.ipopt_iterations_mean, rb.ipopt_iterations_mean);
  EXPECT_EQ(ra.failures, 0);
  EXPECT_EQ(rb.failures, 0);
  EXPECT_LT(ra.ipopt_iterations_mean, 0.8 * rb.ipopt_iterations_mean);
  EXPECT_LT((ra.rmse - rb.rmse).cwiseAbs().maxCoeff(), 1e-6);
}

// IpoptOptions::cost_resolution on f = F0 + sum (a_i e_i^2 / 2 + e_i^4 / 4)
// (e = U - c) plus a deterministic wiggle of relative size 1e-12 that the
// gradient does not see (a GP mean's rounding noise, in kind), with the
// Hessian 2 diag(a) given (twice the curvature at c: every full step halves
// e, so the iteration is long). Once the wiggle hides the decrease, Ipopt's
// line search backtracks to tiny steps: with the option the solve stops
// there, converged, within the wiggle's floor of c (a e^2 / 2 = 1e-8 at
// e = 2e-4 for the smallest a); without it, it takes more iterations
// (measured: 14 against 93, Ipopt's acceptable level). A trial point that
// fails to evaluate (the first one here) does not make that stop a failure.
TEST(IpoptSolverCostResolution, StopsWhereTheCostsNoiseHidesTheDecrease) {
  class Noisy : public BoxConstrainedProblem {
   public:
    explicit Noisy(bool fail_first_trial) : fail_first_trial_(fail_first_trial) {}
    bool Evaluate(const Eigen::VectorXd& U, double* f, Eigen::VectorXd* g,
                  Eigen::MatrixXd* H) override {
      if (g == nullptr && fail_first_trial_) {
        fail_first_trial_ = false;
        return false;
      }
      const Eigen::VectorXd e = U - c_;
      const double f0 = 1e4;
      *f = f0 + 0.5 * e.dot(a_.cwiseProduct(e)) + 0.25 * e.array().pow(4).sum() +
           1e-12 * f0 * std::sin(1e7 * U.sum());
      if (g) *g = a_.cwiseProduct(e) + e.array().pow(3).matrix();
      if (H) *H = (2.0 * a_).asDiagonal();
      return true;
    }
    Eigen::Vector4d c_{0.3, -0.2, 0.1, 0.5}, a_{1.0, 2.0, 0.5, 1.5};
    bool fail_first_trial_;
  };
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(4, -INFINITY);
  const Eigen::VectorXd hi = Eigen::VectorXd::Constant(4, INFINITY);
  auto solve = [&](bool fail_first_trial, double resolution, Eigen::VectorXd* U) {
    IpoptOptions o;
    o.cost_resolution = resolution;
    IpoptSolver solver(4, o);
    Noisy problem(fail_first_trial);
    *U = Eigen::VectorXd::Zero(4);
    return solver.Solve(&problem, lo, hi, U);
  };
  const Eigen::Vector4d c = Noisy(false).c_;
  Eigen::VectorXd plain, stopped, after_failure;
  const IpoptSolver::Result r_plain = solve(false, 0.0, &plain);
  const IpoptSolver::Result r_stop = solve(false, 1e-10, &stopped);
  EXPECT_EQ(r_stop.status, Status::kConverged);
  EXPECT_STREQ(r_stop.message, "Ipopt: stopped at the cost's resolution");
  EXPECT_LT((stopped - c).cwiseAbs().maxCoeff(), 2e-4);
  EXPECT_LT(r_stop.iterations, r_plain.iterations)
      << "without: " << r_plain.message << ", " << r_plain.iterations << " iterations";
  const IpoptSolver::Result r_fail = solve(true, 1e-10, &after_failure);
  EXPECT_EQ(r_fail.status, Status::kConverged) << r_fail.message;
  EXPECT_STREQ(r_fail.message, "Ipopt: stopped at the cost's resolution");
  EXPECT_LT((after_failure - c).cwiseAbs().maxCoeff(), 2e-4);
}

// A smooth quadratic whose Hessian underestimates the curvature of e_1 by 4:
// from e = (1, 1) with a = (1, 8) the full step ends where the cost started,
// the half step is accepted, and there the derivative along the step is
// exactly 0 (a stand-in for a predicted decrease that is not one). The stop
// must not fire on such a shortened step: the solve reaches c, with the
// option's iterates those of the solve without it.
TEST(IpoptSolverCostResolution, DoesNotStopAfterAFewHalvingsOfASmoothCost) {
  class Underestimated : public BoxConstrainedProblem {
   public:
    bool Evaluate(const Eigen::VectorXd& U, double* f, Eigen::VectorXd* g,
                  Eigen::MatrixXd* H) override {
      const Eigen::Vector2d e = U - c_;
      *f = 1e4 + 0.5 * e.dot(a_.cwiseProduct(e));
      if (g) *g = a_.cwiseProduct(e);
      if (H) *H = Eigen::Vector2d(a_[0] / 4.0, a_[1]).asDiagonal();
      return true;
    }
    Eigen::Vector2d c_{0.2, -0.4}, a_{1.0, 8.0};
  };
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(2, -INFINITY);
  const Eigen::VectorXd hi = Eigen::VectorXd::Constant(2, INFINITY);
  auto solve = [&](double resolution, Eigen::VectorXd* U) {
    IpoptOptions o;
    o.cost_resolution = resolution;
    IpoptSolver solver(2, o);
    Underestimated problem;
    *U = problem.c_ + Eigen::Vector2d::Ones();
    return solver.Solve(&problem, lo, hi, U);
  };
  Eigen::VectorXd plain, with_option;
  const IpoptSolver::Result r0 = solve(0.0, &plain);
  const IpoptSolver::Result r1 = solve(1e-10, &with_option);
  EXPECT_EQ(r1.status, Status::kConverged);
  EXPECT_STRNE(r1.message, "Ipopt: stopped at the cost's resolution");
  EXPECT_EQ(r1.iterations, r0.iterations);
  EXPECT_EQ(with_option, plain);
  EXPECT_LT((with_option - Underestimated().c_).cwiseAbs().maxCoeff(), 1e-7);
}

TEST(IpoptNmpcOptions, BadOptionsAreNamed) {
  auto message = [](const IpoptNmpcOptions& o) {
    std::string why;
    return o.IsValid(2, &why) ? std::string("valid") : why;
  };
  IpoptNmpcOptions o;
  o.torque_limit = Eigen::Vector2d(25.0, -1.0);
  EXPECT_NE(message(o).find("torque_limit(1)"), std::string::npos);
  o = IpoptNmpcOptions{};
  o.ipopt.hessian = "exact";
  EXPECT_NE(message(o).find("hessian"), std::string::npos);
  o = IpoptNmpcOptions{};
  o.ipopt.tolerance = 0;
  EXPECT_NE(message(o).find("tolerance"), std::string::npos);
  o = IpoptNmpcOptions{};
  o.ipopt.cost_resolution = -1e-10;
  EXPECT_NE(message(o).find("cost_resolution"), std::string::npos);
  o.ipopt.cost_resolution = 1e-3;  // would stop at almost any shortened step
  EXPECT_NE(message(o).find("cost_resolution"), std::string::npos);
  o = IpoptNmpcOptions{};
  o.ipopt.linear_solver = "ma27";  // HSL: not in Debian's Ipopt
  // Ipopt checks the linear solver when it solves: a solver failure, a
  // finite fallback torque.
  IpoptNmpc<TwoLinkArm> c(kNominal, o);
  Eigen::Vector2d tau;
  const StepSummary s = c.Step(Eigen::Vector4d(0.5, 0.0, 0.0, 0.0), Preview(0.0), &tau);
  EXPECT_EQ(s.status, Status::kSolverFailure) << s.message;
  EXPECT_TRUE(tau.allFinite());
}

TEST(HybridMpcQp, IpoptFindsNoBetterPointThanTheBoxQp) {
  // The hybrid MPC's torque-constrained QPs of a torque-limited run (every
  // fourth, to keep the sanitizer build quick), solved again by Ipopt.
  const std::vector<testing::RecordedQp> qps = testing::RecordHybridMpcQps(0.3);
  ASSERT_GT(qps.size(), 100u);
  IpoptOptions o;
  o.tolerance = 1e-10;
  o.warm_start = false;
  IpoptSolver solver(static_cast<int>(qps[0].g.size()), o);
  double worst_value = 0.0, worst_point = 0.0;
  for (size_t k = 0; k < qps.size(); k += 4) {
    const testing::RecordedQp& qp = qps[k];
    testing::QuadraticProblem problem(&qp);
    Eigen::VectorXd d = Eigen::VectorXd::Zero(qp.g.size());
    const IpoptSolver::Result r = solver.Solve(&problem, qp.lo, qp.hi, &d);
    ASSERT_EQ(r.status, Status::kConverged) << r.message;
    double f_ipopt = 0.0, f_box = 0.0;
    ASSERT_TRUE(problem.Evaluate(d, &f_ipopt, nullptr, nullptr));
    ASSERT_TRUE(problem.Evaluate(qp.solution, &f_box, nullptr, nullptr));
    // The box QP's value is never above Ipopt's (beyond rounding).
    worst_value = std::max(worst_value, (f_box - f_ipopt) / (1.0 + std::abs(f_box)));
    worst_point = std::max(worst_point, (d - qp.solution).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_value, 1e-12);
  // The points agree but along nearly flat directions of H (measured: up to
  // 2e-4 N m once in 771 QPs, with equal values to 1e-12).
  EXPECT_LT(worst_point, 1e-3);
}

}  // namespace
}  // namespace nmpc
