// SqpSolver on a small nonlinear problem with every kind of row: the KKT
// conditions at its solution checked by central differences of the
// Lagrangian written here from the problem's functors (not the solver's
// linearisation), the real-time iteration iterated to the same solution,
// and each failure mapped to a status and a safe command.
#include "nmpc/ocp/sqp_solver.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "common/pendulum_problem.h"

namespace nmpc {
namespace {

using Solver = SqpSolver<PendulumTracking>;
constexpr int kN = 20;

OcpConstraints<PendulumTracking> Rows() {
  OcpConstraints<PendulumTracking> c;
  c.BoundInput(0, -8.0, 8.0);
  c.BoundState(1, -2.0, 2.0);  // angular rate
  c.BoundPath(0, -5.0, 5.0);
  return c;
}

SqpOptions Options(bool rti = false) {
  SqpOptions o;
  o.horizon = kN;
  o.max_iterations = 100;
  o.real_time_iteration = rti;
  return o;
}

void SetTarget(Solver* s, double angle) {
  for (int k = 0; k <= kN; ++k) s->SetParameter(k, Eigen::Matrix<double, 1, 1>(angle));
}

// The Lagrangian of the NLP at w = (x_0 .. x_N, u_0 .. u_{N-1}) with the
// solver's multipliers, written from the problem's definition:
//   L = cost + pi_0'(x0 - x_0) + sum pi_{k+1}'(f(x_k, u_k) - x_{k+1})
//       - sum lam_lo (g - lo) + sum lam_hi (g - hi)
double Lagrangian(const PendulumTracking& p, const Solver& s, const Eigen::Vector2d& x0,
                  const std::vector<double>& w) {
  auto X = [&](int k, int i) { return w[k * 2 + i]; };
  auto U = [&](int k) { return w[(kN + 1) * 2 + k]; };
  const double target = s.parameter(0)[0];
  double L = 0.0;
  for (int i = 0; i < 2; ++i) L += s.dynamics_multiplier(0)[i] * (x0[i] - X(0, i));
  for (int k = 0; k < kN; ++k) {
    const double x[2] = {X(k, 0), X(k, 1)}, u[1] = {U(k)};
    double r[3], f[2], h[1];
    p.Residual(x, u, &target, r);
    L += 0.5 * (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    p.Dynamics(x, u, &target, f);
    for (int i = 0; i < 2; ++i) L += s.dynamics_multiplier(k + 1)[i] * (f[i] - X(k + 1, i));
    p.PathConstraint(x, u, &target, h);
    const auto& lam = s.inequality_multipliers(k);
    // Rows: input 0, states 1..2, path 3.
    L += -lam(0, 0) * (u[0] + 8.0) + lam(0, 1) * (u[0] - 8.0);
    if (k > 0) L += -lam(2, 0) * (x[1] + 2.0) + lam(2, 1) * (x[1] - 2.0);
    L += -lam(3, 0) * (h[0] + 5.0) + lam(3, 1) * (h[0] - 5.0);
  }
  const double xN[2] = {X(kN, 0), X(kN, 1)};
  double rN[2];
  p.TerminalResidual(xN, &target, rN);
  L += 0.5 * (rN[0] * rN[0] + rN[1] * rN[1]);
  const auto& lam = s.inequality_multipliers(kN);
  L += -lam(2, 0) * (xN[1] + 2.0) + lam(2, 1) * (xN[1] - 2.0);
  return L;
}

std::vector<double> Variables(const Solver& s) {
  std::vector<double> w;
  for (int k = 0; k <= kN; ++k) w.insert(w.end(), {s.state(k)[0], s.state(k)[1]});
  for (int k = 0; k < kN; ++k) w.push_back(s.input(k)[0]);
  return w;
}

class SqpShooting : public ::testing::TestWithParam<SqpOptions::Shooting> {};

TEST_P(SqpShooting, SolutionSatisfiesKktByDifferences) {
  const PendulumTracking problem;
  SqpOptions o = Options();
  o.shooting = GetParam();
  Solver s(problem, Rows(), o);
  SetTarget(&s, 1.2);  // a swing up from hanging (-pi/2) against the rate bound
  const Eigen::Vector2d x0(-M_PI / 2, 0.0);
  const OcpSummary& sum = s.Solve(x0);
  ASSERT_EQ(sum.status, Status::kConverged) << sum.BriefReport();
  const std::vector<double> w = Variables(s);
  // Feasibility, from the functors.
  double defect = (x0 - s.state(0)).lpNorm<Eigen::Infinity>();
  int rate_active = 0;
  for (int k = 0; k < kN; ++k) {
    Eigen::Vector2d f;
    problem.Dynamics(s.state(k).data(), s.input(k).data(), nullptr, f.data());
    defect = std::max(defect, (f - s.state(k + 1)).lpNorm<Eigen::Infinity>());
    EXPECT_LE(std::abs(s.input(k)[0]), 8.0 + 1e-9);
    EXPECT_LE(std::abs(s.state(k + 1)[1]), 2.0 + 1e-7);
    rate_active += std::abs(s.state(k + 1)[1]) > 2.0 - 1e-6;
  }
  EXPECT_LT(defect, 1e-8);
  EXPECT_GT(rate_active, 0) << "the rate bound should bind on the way up";
  // Stationarity of the Lagrangian by central differences.
  double worst = 0.0;
  for (size_t i = 0; i < w.size(); ++i) {
    if (i < 2) continue;  // x_0: fixed by pi_0's row
    std::vector<double> a = w, b = w;
    const double h = 1e-6 * std::max(1.0, std::abs(w[i]));
    a[i] += h;
    b[i] -= h;
    const double g = (Lagrangian(problem, s, x0, a) - Lagrangian(problem, s, x0, b)) / (2 * h);
    worst = std::max(worst, std::abs(g));
  }
  EXPECT_LT(worst, 1e-5) << "Lagrangian gradient";
  // Multipliers of inequalities are non-negative and complementary.
  for (int k = 0; k <= kN; ++k) {
    EXPECT_GE(s.inequality_multipliers(k).minCoeff(), -1e-9);
  }
}

INSTANTIATE_TEST_SUITE_P(SqpSolver, SqpShooting,
                         ::testing::Values(SqpOptions::Shooting::kMultiple,
                                           SqpOptions::Shooting::kSingle));

// Single shooting: every iterate's states are the simulation of its inputs
// from x0, so the infeasibility at each iterate (the log's record: |x0 -
// x_0|_1 + defects + hard violations, with only an input box here) is 0 to
// the bit, where multiple shooting's iterates have defects; both reach the
// same solution, over a closed loop with shifts, and a functor that fails
// on the simulated trajectory is a model failure.
TEST(SqpSolver, SingleShootingIteratesAreSimulations) {
  const PendulumTracking problem;
  OcpConstraints<PendulumTracking> box;
  box.BoundInput(0, -8.0, 8.0);
  std::vector<double> single_theta, multiple_theta;
  SqpOptions so = Options(), mo = Options();
  so.shooting = SqpOptions::Shooting::kSingle;
  so.log = [&](const SqpIteration& r) { single_theta.push_back(r.infeasibility); };
  mo.log = [&](const SqpIteration& r) { multiple_theta.push_back(r.infeasibility); };
  Solver single(problem, box, so), multiple(problem, box, mo);
  Eigen::Vector2d x(-M_PI / 2, 0.0);
  for (int step = 0; step < 10; ++step) {
    for (Solver* s : {&single, &multiple}) SetTarget(s, 1.0 + 0.05 * step);
    ASSERT_EQ(single.Solve(x).status, Status::kConverged) << step;
    ASSERT_EQ(multiple.Solve(x).status, Status::kConverged) << step;
    EXPECT_NEAR(single.command()[0], multiple.command()[0], 1e-7) << step;
    for (int k = 1; k <= kN; ++k) {
      EXPECT_LT((single.state(k) - multiple.state(k)).lpNorm<Eigen::Infinity>(), 1e-7) << step;
    }
    Eigen::Vector2d next;
    ASSERT_TRUE(problem.Dynamics(x.data(), single.command().data(), nullptr, next.data()));
    x = next + Eigen::Vector2d(0.01, -0.02);  // a plant a little off the model
    std::vector<double> before(kN);
    for (int k = 0; k < kN; ++k) before[k] = single.input(k)[0];
    single.ShiftWarmStart();
    multiple.ShiftWarmStart();
    // The single-shooting shift moves the inputs as multiple shooting's.
    for (int k = 0; k < kN; ++k) {
      EXPECT_EQ(single.input(k)[0], before[std::min(k + 1, kN - 1)]) << step << " " << k;
    }
  }
  ASSERT_FALSE(single_theta.empty());
  for (double t : single_theta) EXPECT_EQ(t, 0.0);
  EXPECT_GT(*std::max_element(multiple_theta.begin(), multiple_theta.end()), 1e-6)
      << "multiple shooting's iterates should have had defects";
  // The pendulum's functors fail above q = 2 (fail_above): a start below it
  // whose inputs drive the simulation there fails as a model failure.
  PendulumTracking failing;
  failing.fail_above = true;
  Solver s(failing, box, so);
  SetTarget(&s, 0.5);
  s.SetInitialGuess(Eigen::Matrix<double, 1, 1>(8.0));
  const OcpSummary& r = s.Solve(Eigen::Vector2d(1.9, 3.0));
  EXPECT_EQ(r.status, Status::kModelFailure) << r.BriefReport();
  EXPECT_TRUE(s.command().allFinite());
  EXPECT_LE(std::abs(s.command()[0]), 8.0);
  for (int k = 0; k < kN; ++k) EXPECT_EQ(s.input(k)[0], 8.0) << "the guess, restored";
  // The real-time iteration ignores the option: the same steps to the bit.
  SqpOptions rs = Options(/*rti=*/true), rm = Options(/*rti=*/true);
  rs.shooting = SqpOptions::Shooting::kSingle;
  Solver rti_single(problem, box, rs), rti_multiple(problem, box, rm);
  Eigen::Vector2d xr(-0.4, 0.2);
  for (int step = 0; step < 10; ++step) {
    for (Solver* t : {&rti_single, &rti_multiple}) {
      SetTarget(t, 0.5);
      t->Prepare();
    }
    ASSERT_FALSE(IsFailure(rti_single.Feedback(xr).status)) << step;
    ASSERT_FALSE(IsFailure(rti_multiple.Feedback(xr).status)) << step;
    ASSERT_EQ(rti_single.command()[0], rti_multiple.command()[0]) << step;
    for (int k = 0; k <= kN; ++k) ASSERT_EQ(rti_single.state(k), rti_multiple.state(k)) << step;
    Eigen::Vector2d next;
    ASSERT_TRUE(problem.Dynamics(xr.data(), rti_single.command().data(), nullptr, next.data()));
    xr = next;
    rti_single.ShiftWarmStart();
    rti_multiple.ShiftWarmStart();
  }
}

// Multiple shooting's shift, both ways (SqpOptions::shift_ends), on a guess
// that is not dynamically consistent (x_1 != f(x_0, u_0), x_N != f(x_N,
// u_{N-1})), against the states predicted here from the functor: kEvaluate
// puts f(x_0, u_0) at x_0 and f(x_N, u_{N-1}) at x_N, kCopy puts the old x_1
// at x_0 and keeps x_N; the states between and the inputs move the same way
// in both. Where the evaluation fails, kEvaluate falls back to the copy at
// either end. Then two real-time closed loops, one with each shift, on the
// model itself pushed by an unmodelled rate for the first 20 steps: the
// commands stay close, and both settle where a converged SQP's closed loop
// does.
TEST(SqpSolver, ShiftEndsEvaluatedOrCopied) {
  PendulumTracking problem;
  problem.fail_above = true;  // Dynamics fails where q > 2
  SqpOptions eo = Options(), co = Options();
  co.shift_ends = SqpOptions::ShiftEnds::kCopy;
  // first_q: x_0's angle (above 2: its evaluation fails); last_q: x_N's.
  auto check = [&](double first_q, double last_q) {
    SCOPED_TRACE(testing::Message() << "x_0 angle " << first_q << ", x_N angle " << last_q);
    std::vector<Eigen::Vector2d> x(kN + 1);
    std::vector<Eigen::Matrix<double, 1, 1>> u(kN);
    for (int k = 0; k <= kN; ++k) x[k] = Eigen::Vector2d(-0.8 + 0.07 * k, 0.4 - 0.03 * k);
    for (int k = 0; k < kN; ++k) u[k][0] = 0.5 * std::cos(k);
    x[0][0] = first_q;
    x[kN][0] = last_q;
    Solver evaluating(problem, Rows(), eo), copying(problem, Rows(), co);
    for (Solver* s : {&evaluating, &copying}) {
      SetTarget(s, 0.6);
      s->SetInitialGuess(x, u);
      s->ShiftWarmStart();
    }
    Eigen::Vector2d f0, fN;
    const bool ok0 = problem.Dynamics(x[0].data(), u[0].data(), nullptr, f0.data());
    const bool okN = problem.Dynamics(x[kN].data(), u[kN - 1].data(), nullptr, fN.data());
    ASSERT_EQ(ok0, first_q <= 2.0);
    ASSERT_EQ(okN, last_q <= 2.0);
    if (ok0) {
      ASSERT_GT((f0 - x[1]).norm(), 1e-2) << "the x_0 ends should differ between the shifts";
      EXPECT_LT((evaluating.state(0) - f0).lpNorm<Eigen::Infinity>(), 1e-12);
    } else {
      EXPECT_EQ(evaluating.state(0), x[1]) << "the copy, when the evaluation fails";
    }
    if (okN) {
      ASSERT_GT((fN - x[kN]).norm(), 1e-2) << "the x_N ends should differ between the shifts";
      EXPECT_LT((evaluating.state(kN) - fN).lpNorm<Eigen::Infinity>(), 1e-12);
    } else {
      EXPECT_EQ(evaluating.state(kN), x[kN]) << "kept, when the evaluation fails";
    }
    EXPECT_EQ(copying.state(0), x[1]);
    EXPECT_EQ(copying.state(kN), x[kN]);
    for (int k = 1; k < kN; ++k) {
      EXPECT_EQ(evaluating.state(k), x[k + 1]) << k;
      EXPECT_EQ(copying.state(k), x[k + 1]) << k;
    }
    for (int k = 0; k < kN; ++k) {
      const double want = u[std::min(k + 1, kN - 1)][0];
      EXPECT_EQ(evaluating.input(k)[0], want) << k;
      EXPECT_EQ(copying.input(k)[0], want) << k;
    }
  };
  check(-0.8, 0.5);
  check(2.5, 0.5);   // x_0's evaluation fails
  check(-0.8, 2.5);  // x_N's evaluation fails
  problem.fail_above = false;
  // The real-time iteration with each shift.
  SqpOptions er = Options(/*rti=*/true), cr = Options(/*rti=*/true);
  cr.shift_ends = SqpOptions::ShiftEnds::kCopy;
  Solver rti_evaluating(problem, Rows(), er), rti_copying(problem, Rows(), cr);
  Solver converged(problem, Rows(), Options());  // the reference loop
  SetTarget(&converged, 0.6);
  Eigen::Vector2d xe(-0.8, 0.4), xc = xe, xs = xe;
  double worst = 0.0;
  for (int step = 0; step < 80; ++step) {
    for (Solver* s : {&rti_evaluating, &rti_copying}) {
      SetTarget(s, 0.6);
      s->Prepare();
    }
    ASSERT_FALSE(IsFailure(rti_evaluating.Feedback(xe).status)) << step;
    ASSERT_FALSE(IsFailure(rti_copying.Feedback(xc).status)) << step;
    worst = std::max(worst, std::abs(rti_evaluating.command()[0] - rti_copying.command()[0]));
    ASSERT_EQ(converged.Solve(xs).status, Status::kConverged) << step;
    Eigen::Vector2d ne, nc, ns;
    ASSERT_TRUE(problem.Dynamics(xe.data(), rti_evaluating.command().data(), nullptr, ne.data()));
    ASSERT_TRUE(problem.Dynamics(xc.data(), rti_copying.command().data(), nullptr, nc.data()));
    ASSERT_TRUE(problem.Dynamics(xs.data(), converged.command().data(), nullptr, ns.data()));
    const Eigen::Vector2d push(0.0, step < 20 ? 0.02 : 0.0);  // unmodelled, then none
    xe = ne + push;
    xc = nc + push;
    xs = ns + push;
    for (Solver* s : {&rti_evaluating, &rti_copying, &converged}) s->ShiftWarmStart();
  }
  EXPECT_GT(worst, 0.0) << "the shifts should give different iterates";
  EXPECT_LT(worst, 1e-4) << "the largest command difference, of inputs up to 8";
  EXPECT_LT((xe - xc).lpNorm<Eigen::Infinity>(), 1e-6);
  // Both settle where the converged loop does (the cost's own offset from
  // 0.6: gravity needs a torque that R weighs), not where they started; to
  // 2.2e-4 (measured), since one step a period from the shifted plan has a
  // fixed point of its own (the same with either shift).
  EXPECT_LT((xe - xs).lpNorm<Eigen::Infinity>(), 5e-4);
  EXPECT_LT((xc - xs).lpNorm<Eigen::Infinity>(), 5e-4);
  EXPECT_GT((xs - Eigen::Vector2d(-0.8, 0.4)).norm(), 1.0);
}

TEST(SqpSolver, RealTimeIterationsConvergeToTheSqpSolution) {
  const PendulumTracking problem;
  const Eigen::Vector2d x0(-0.3, 0.5);
  Solver sqp(problem, Rows(), Options());
  SetTarget(&sqp, 0.4);
  ASSERT_EQ(sqp.Solve(x0).status, Status::kConverged);
  Solver rti(problem, Rows(), Options(/*rti=*/true));
  SetTarget(&rti, 0.4);
  for (int i = 0; i < 40; ++i) {
    rti.Prepare();
    ASSERT_FALSE(IsFailure(rti.Feedback(x0).status)) << i;
  }
  for (int k = 0; k <= kN; ++k) {
    EXPECT_LT((rti.state(k) - sqp.state(k)).lpNorm<Eigen::Infinity>(), 1e-7) << k;
    if (k < kN) EXPECT_LT(std::abs(rti.input(k)[0] - sqp.input(k)[0]), 1e-7) << k;
  }
}

// Without inequality rows the real-time Feedback computes u_0 alone and
// leaves the rest of its step to the next call that reads or changes the
// plan; with rti_residuals it expands the whole step at once, as it did
// before. The two agree to the bit over a closed loop whose plan is read
// through the accessors, shifted, fed back twice without a Prepare, reset
// or given a new guess.
TEST(SqpSolver, DeferredFeedbackStepEqualsTheExpandedOne) {
  const PendulumTracking problem;
  SqpOptions eager_options = Options(/*rti=*/true);
  eager_options.rti_residuals = true;
  Solver lazy(problem, {}, Options(/*rti=*/true)), eager(problem, {}, eager_options);
  Eigen::Vector2d x(-0.6, 0.3);
  for (int step = 0; step < 30; ++step) {
    for (Solver* s : {&lazy, &eager}) SetTarget(s, 0.5 + 0.02 * step);
    if (step % 7 != 3) {
      lazy.Prepare();
      eager.Prepare();
    }
    ASSERT_EQ(lazy.Feedback(x).status, Status::kSuccess) << step;
    ASSERT_EQ(eager.Feedback(x).status, Status::kSuccess) << step;
    ASSERT_EQ(lazy.command()[0], eager.command()[0]) << step;
    if (step % 2 == 0) {
      for (int k = 0; k <= kN; ++k) {
        ASSERT_EQ(lazy.state(k), eager.state(k)) << step << " " << k;
        ASSERT_EQ(lazy.dynamics_multiplier(k), eager.dynamics_multiplier(k)) << step << " " << k;
        if (k < kN) ASSERT_EQ(lazy.input(k), eager.input(k)) << step << " " << k;
      }
      ASSERT_EQ(lazy.input(0)[0], lazy.command()[0]);
      ASSERT_EQ(lazy.state(0), x);
    }
    Eigen::Vector2d next;
    ASSERT_TRUE(problem.Dynamics(x.data(), lazy.command().data(), nullptr, next.data()));
    x = next;
    if (step % 5 != 4) {
      lazy.ShiftWarmStart();
      eager.ShiftWarmStart();
    }
    // A pending step (odd steps read nothing, steps 4, 9, ... do not shift)
    // must not survive a reset or a new guess.
    if (step == 19) {
      lazy.Reset();
      eager.Reset();
    } else if (step == 9) {
      lazy.SetInitialGuess(Eigen::Matrix<double, 1, 1>(0.5));
      eager.SetInitialGuess(Eigen::Matrix<double, 1, 1>(0.5));
    }
  }
  EXPECT_LT(std::abs(x[0] - 0.5 - 0.02 * 29), 0.1) << "the loop should track its target";
  for (int k = 0; k <= kN; ++k) EXPECT_EQ(lazy.state(k), eager.state(k)) << k;
}

// The pendulum with a weight a user changes between solves, its residual's
// Jacobian declared constant or not: the SQP keeps the stages' J'J blocks
// from its first QP in the first case, builds them again after
// mutable_problem(), and gives the same iterates as when it builds them at
// every QP.
template <bool kConstant>
struct WeightedPendulum : PendulumTracking {
  static constexpr bool kConstantResidualJacobian = kConstant;
  double w = 3.0;
  template <typename T>
  bool Residual(const T* x, const T* u, const double* p, T* r) const {
    r[0] = T(w) * (x[0] - T(p[0]));
    r[1] = T(0.5) * x[1];
    r[2] = T(0.3) * u[0];
    return true;
  }
};

template <class P>
void TargetOf(SqpSolver<P>* s, double angle) {
  for (int k = 0; k <= kN; ++k) s->SetParameter(k, Eigen::Matrix<double, 1, 1>(angle));
}

TEST(SqpSolver, ConstantResidualJacobianGivesTheSameIterates) {
  OcpConstraints<WeightedPendulum<true>> ca;
  OcpConstraints<WeightedPendulum<false>> cb;
  ca.BoundInput(0, -8.0, 8.0);
  cb.BoundInput(0, -8.0, 8.0);
  SqpSolver<WeightedPendulum<true>> a(WeightedPendulum<true>{}, ca, Options());
  SqpSolver<WeightedPendulum<false>> b(WeightedPendulum<false>{}, cb, Options());
  TargetOf(&a, 1.0);
  TargetOf(&b, 1.0);
  Eigen::Vector2d x(-0.5, 0.0);
  for (int step = 0; step < 12; ++step) {
    if (step == 6) {
      a.mutable_problem().w = 6.0;
      b.mutable_problem().w = 6.0;
    }
    const OcpSummary& sa = a.Solve(x);
    const OcpSummary& sb = b.Solve(x);
    ASSERT_EQ(sa.status, Status::kConverged) << step;
    ASSERT_EQ(sb.status, Status::kConverged) << step;
    ASSERT_EQ(sa.iterations, sb.iterations) << step;
    ASSERT_EQ(a.command()[0], b.command()[0]) << step;
    for (int k = 0; k <= kN; ++k) ASSERT_EQ(a.state(k), b.state(k)) << step << " " << k;
    Eigen::Vector2d next;
    ASSERT_TRUE(a.problem().Dynamics(x.data(), a.command().data(), nullptr, next.data()));
    x = next;
    a.ShiftWarmStart();
    b.ShiftWarmStart();
  }
}

// measure_time = false reads no clock: every time in the summary is 0, and
// nothing else changes (converged solves with rows, then real-time steps).
TEST(SqpSolver, WithoutTimingTheSameIteratesAndNoTimes) {
  // Without rows the real-time feedback defers its step (Settle, timed too).
  for (int variant = 0; variant < 3; ++variant) {
    const bool rti = variant > 0;
    const OcpConstraints<PendulumTracking> rows =
        variant == 2 ? OcpConstraints<PendulumTracking>() : Rows();
    SqpOptions untimed_options = Options(rti);
    untimed_options.measure_time = false;
    Solver timed(PendulumTracking{}, rows, Options(rti));
    Solver untimed(PendulumTracking{}, rows, untimed_options);
    Eigen::Vector2d x(-0.6, 0.3);
    double timed_total = 0.0;
    for (int step = 0; step < 15; ++step) {
      for (Solver* s : {&timed, &untimed}) {
        SetTarget(s, 0.5 + 0.03 * step);
        if (rti) s->Prepare();
      }
      const OcpSummary& a = rti ? timed.Feedback(x) : timed.Solve(x);
      const OcpSummary& b = rti ? untimed.Feedback(x) : untimed.Solve(x);
      ASSERT_FALSE(IsFailure(a.status)) << rti << " " << step;
      ASSERT_EQ(a.status, b.status) << rti << " " << step;
      ASSERT_EQ(a.iterations, b.iterations) << rti << " " << step;
      ASSERT_EQ(a.qp_iterations, b.qp_iterations) << rti << " " << step;
      ASSERT_EQ(timed.command()[0], untimed.command()[0]) << rti << " " << step;
      for (int k = 0; k <= kN; ++k) ASSERT_EQ(timed.state(k), untimed.state(k)) << step << " " << k;
      EXPECT_EQ(b.total_time, 0.0);
      EXPECT_EQ(b.linearization_time, 0.0);
      EXPECT_EQ(b.qp_time, 0.0);
      EXPECT_EQ(b.line_search_time, 0.0);
      timed_total += a.total_time;
      Eigen::Vector2d next;
      ASSERT_TRUE(timed.problem().Dynamics(x.data(), timed.command().data(), nullptr, next.data()));
      x = next;
      timed.ShiftWarmStart();
      untimed.ShiftWarmStart();
    }
    EXPECT_GT(timed_total, 0.0) << "the timed solver should have measured its steps";
  }
}

TEST(SqpSolver, WarmStartAfterShiftTakesFewerIterations) {
  Solver s(PendulumTracking{}, Rows(), Options());
  SetTarget(&s, 0.8);
  const Eigen::Vector2d x0(0.0, 0.0);
  const int cold = s.Solve(x0).iterations;
  Eigen::Vector2d x1;
  PendulumTracking{}.Dynamics(x0.data(), s.command().data(), nullptr, x1.data());
  s.ShiftWarmStart();
  const int warm = s.Solve(x1).iterations;
  EXPECT_LT(warm, cold);
  EXPECT_LE(warm, 3);
}

// A pendulum whose stage residual is NaN where q > 2 (its functor returns
// true): the solvers must see it as a model failure.
struct NanPendulum : PendulumTracking {
  template <typename T>
  bool Residual(const T* x, const T* u, const double* p, T* r) const {
    PendulumTracking::Residual(x, u, p, r);
    if (ValuePart(x[0]) > 2.0) r[1] = T(NAN);
    return true;
  }
};

TEST(SqpSolver, FailuresGiveAStatusAndASafeCommand) {
  {  // non-finite measurement: invalid input, the fallback's command
    SqpOptions o = Options();
    o.fallback = [](const double*, double* u) {
      u[0] = 1.5;
      return true;
    };
    Solver s(PendulumTracking{}, Rows(), o);
    SetTarget(&s, 0.5);
    const OcpSummary& r = s.Solve(Eigen::Vector2d(NAN, 0.0));
    EXPECT_EQ(r.status, Status::kInvalidInput);
    EXPECT_STRNE(r.message, "");
    EXPECT_EQ(s.command()[0], 1.5);
  }
  {  // a non-finite parameter
    Solver s(PendulumTracking{}, Rows(), Options());
    SetTarget(&s, 0.5);
    s.SetParameter(7, Eigen::Matrix<double, 1, 1>(INFINITY));
    EXPECT_EQ(s.Solve(Eigen::Vector2d(0.0, 0.0)).status, Status::kInvalidInput);
    EXPECT_TRUE(s.command().allFinite());
  }
  {  // a functor that fails where the start already is: model failure
    PendulumTracking p;
    p.fail_above = true;
    Solver s(p, Rows(), Options());
    SetTarget(&s, 0.5);
    const OcpSummary& r = s.Solve(Eigen::Vector2d(2.5, 0.0));
    EXPECT_EQ(r.status, Status::kModelFailure);
    EXPECT_TRUE(s.command().allFinite());
    EXPECT_LE(std::abs(s.command()[0]), 8.0);
    // The fallback is called with the measured state, not the warm start's.
    SqpOptions o = Options();
    Eigen::Vector2d seen(NAN, NAN);
    o.fallback = [&seen](const double* x, double* u) {
      seen << x[0], x[1];
      u[0] = -1.0;
      return true;
    };
    Solver f(p, Rows(), o);
    SetTarget(&f, 0.5);
    EXPECT_EQ(f.Solve(Eigen::Vector2d(2.5, 0.25)).status, Status::kModelFailure);
    EXPECT_EQ(seen, Eigen::Vector2d(2.5, 0.25));
    EXPECT_EQ(f.command()[0], -1.0);
  }
  {  // a functor that returns true with a NaN, converged and real-time
    for (const bool rti : {false, true}) {
      SqpOptions o = Options(rti);
      o.fallback = [](const double*, double* u) {
        u[0] = 20.0;  // beyond the input bound: clipped to 8
        return true;
      };
      OcpConstraints<NanPendulum> c;
      c.BoundInput(0, -8.0, 8.0);
      c.BoundPath(0, -5.0, 5.0);
      SqpSolver<NanPendulum> s(NanPendulum{}, c, o);
      for (int k = 0; k <= kN; ++k) s.SetParameter(k, Eigen::Matrix<double, 1, 1>(0.5));
      const OcpSummary& r = rti ? s.Feedback(Eigen::Vector2d(2.5, 0.0)) : s.Solve(Eigen::Vector2d(2.5, 0.0));
      EXPECT_EQ(r.status, Status::kModelFailure) << rti << " " << r.BriefReport();
      EXPECT_STRNE(r.message, "");
      EXPECT_EQ(s.command()[0], 8.0) << rti;
    }
  }
  {  // the real-time feedback at a non-finite measurement, after a prepared step
    Solver s(PendulumTracking{}, Rows(), Options(true));
    SetTarget(&s, 0.5);
    s.Prepare();
    ASSERT_FALSE(IsFailure(s.Feedback(Eigen::Vector2d(0.1, 0.0)).status));
    s.ShiftWarmStart();
    s.Prepare();
    const OcpSummary& r = s.Feedback(Eigen::Vector2d(0.1, NAN));
    EXPECT_EQ(r.status, Status::kInvalidInput);
    EXPECT_TRUE(s.command().allFinite());
    EXPECT_LE(std::abs(s.command()[0]), 8.0);
  }
  {  // a QP stopped at its iteration cap: a failure, the fallback's command
    SqpOptions o = Options();
    o.qp.max_iterations = 1;
    o.fallback = [](const double*, double* u) {
      u[0] = -0.75;
      return true;
    };
    Solver s(PendulumTracking{}, Rows(), o);
    SetTarget(&s, 1.5);  // far: the bounds and the path row are active
    const OcpSummary& r = s.Solve(Eigen::Vector2d(-1.0, 1.5));
    EXPECT_EQ(r.status, Status::kSolverFailure) << r.BriefReport();
    EXPECT_STRNE(r.message, "");
    EXPECT_EQ(s.command()[0], -0.75);
  }
  {  // a hard rate bound the start violates beyond what the input can fix
    OcpConstraints<PendulumTracking> c = Rows();
    c.BoundState(1, -0.1, 0.1);
    SqpOptions no_elastic = Options();
    no_elastic.elastic_penalty = 0.0;
    Solver s(PendulumTracking{}, c, no_elastic);
    SetTarget(&s, 0.5);
    const OcpSummary& r = s.Solve(Eigen::Vector2d(0.0, 6.0));
    EXPECT_TRUE(IsFailure(r.status)) << r.BriefReport();
    EXPECT_TRUE(s.command().allFinite());
    EXPECT_LE(std::abs(s.command()[0]), 8.0);
    // With the elastic QP (the default): infeasible, said so, and the
    // command brakes as hard as the hard path row |u cos q| <= 5 lets it at
    // q = 0 (the least-violating plan), not the fallback's.
    Solver e(PendulumTracking{}, c, Options());
    SetTarget(&e, 0.5);
    const OcpSummary& re = e.Solve(Eigen::Vector2d(0.0, 6.0));
    EXPECT_EQ(re.status, Status::kInfeasible) << re.BriefReport();
    EXPECT_FALSE(IsFailure(re.status));
    EXPECT_GT(re.inequality, 1.0);
    EXPECT_NEAR(e.command()[0], -5.0, 1e-6);
    // Soft, the same problem has a solution and says how far it is violated.
    c.BoundState(1, -0.1, 0.1).Soft(100.0, 100.0);
    Solver soft(PendulumTracking{}, c, Options());
    SetTarget(&soft, 0.5);
    const OcpSummary& rs = soft.Solve(Eigen::Vector2d(0.0, 6.0));
    EXPECT_EQ(rs.status, Status::kConverged) << rs.BriefReport();
    EXPECT_GT(rs.max_soft_violation, 1.0);
  }
}

// A pendulum whose own DynamicsJacobian lies: it reports the input's effect
// reversed and 30 times too strong (-30 B), so that the QP's step raises the
// true cost and every trial of the line search is rejected. The residuals
// the summary reports are then those at the iterate, with its Jacobians, as
// this test computes them from the functors (the same lying ones); the QP
// stages hold the last trial's A and B until the solver linearises the
// iterate again (without that, multiple shooting's stationarity here is
// 0.138683 against the iterate's 0.138607). The single-shooting case cannot
// catch that: its largest residual is the terminal stage's, which has no A
// or B; it checks the rest of the residuals after a failed search.
struct LyingPendulum : PendulumTracking {
  bool DynamicsJacobian(const double* x, const double* u, const double* p, double* x_next,
                        double* A, double* B) const {
    using J = ceres::Jet<double, 3>;
    const J xj[2] = {J(x[0], 0), J(x[1], 1)}, uj[1] = {J(u[0], 2)};
    J f[2];
    if (!Dynamics(xj, uj, p, f)) return false;
    for (int i = 0; i < 2; ++i) {
      x_next[i] = f[i].a;
      A[i] = f[i].v[0];      // column-major 2x2
      A[2 + i] = f[i].v[1];
      B[i] = -30.0 * f[i].v[2];
    }
    return true;
  }
};

TEST(SqpSolver, FailedLineSearchReportsTheIteratesResiduals) {
  static_assert(OcpTraits<LyingPendulum>::kHasDynamicsJacobian);
  for (const auto shooting : {SqpOptions::Shooting::kMultiple, SqpOptions::Shooting::kSingle}) {
    SqpOptions o = Options();
    o.shooting = shooting;
    o.cost_resolution = 0.0;  // no early stop: the line search decides
    o.max_line_search_steps = 1;  // trials at 1 and 1/2: far from the iterate
    const LyingPendulum p;
    SqpSolver<LyingPendulum> s(p, OcpConstraints<LyingPendulum>(), o);
    TargetOf(&s, 1.0);
    const Eigen::Vector2d x0(-0.5, 0.0);
    const OcpSummary& r = s.Solve(x0);
    ASSERT_EQ(r.status, Status::kLineSearchFailed) << r.BriefReport();
    // Stationarity at the iterate, from the functors: per stage
    // gx = Jx'r - pi_k + A'pi_{k+1} (k >= 1), gu = Ju'r + B'pi_{k+1}, and
    // at N gx = JxN'rN - pi_N (r = (3 (q - p), 0.5 dq, 0.3 u), rN = (10 (q -
    // p), 2 dq); no rows).
    double stat = 0.0;
    for (int k = 0; k < kN; ++k) {
      const Eigen::Vector2d x = s.state(k);
      const double u = s.input(k)[0], target = 1.0;
      Eigen::Vector2d f;
      Eigen::Matrix2d A;
      Eigen::Vector2d B;
      ASSERT_TRUE(p.DynamicsJacobian(x.data(), &u, &target, f.data(), A.data(), B.data()));
      const Eigen::Vector2d jr(3.0 * 3.0 * (x[0] - target), 0.5 * 0.5 * x[1]);
      const Eigen::Vector2d pi = s.dynamics_multiplier(k), pn = s.dynamics_multiplier(k + 1);
      const Eigen::Vector2d gx = jr - pi + A.transpose() * pn;
      const double gu = 0.3 * 0.3 * u + B.dot(pn);
      if (k > 0) stat = std::max(stat, gx.lpNorm<Eigen::Infinity>());
      stat = std::max(stat, std::abs(gu));
    }
    const Eigen::Vector2d xn = s.state(kN);
    const Eigen::Vector2d gn =
        Eigen::Vector2d(100.0 * (xn[0] - 1.0), 4.0 * xn[1]) - s.dynamics_multiplier(kN);
    stat = std::max(stat, gn.lpNorm<Eigen::Infinity>());
    EXPECT_GT(stat, 1e-3);  // the lying Jacobian's point is far from stationary
    EXPECT_NEAR(r.stationarity, stat, 1e-12 * std::max(1.0, stat)) << r.BriefReport();
  }
}

TEST(SqpSolver, BadSetUpThrowsNamingTheField) {
  OcpConstraints<PendulumTracking> c;
  c.BoundInput(0, 2.0, 1.0);
  try {
    Solver s(PendulumTracking{}, c, Options());
    FAIL() << "lo > hi accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("input bound 0"), std::string::npos) << e.what();
  }
  SqpOptions o = Options();
  o.horizon = 0;
  try {
    Solver s(PendulumTracking{}, Rows(), o);
    FAIL() << "horizon 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("horizon"), std::string::npos) << e.what();
  }
  EXPECT_THROW(c.BoundPath(1, 0.0, 1.0), std::out_of_range);
  // A soft row without weight, a negative margin: named by the row.
  for (int bad = 0; bad < 2; ++bad) {
    OcpConstraints<PendulumTracking> w = Rows();
    if (bad == 0) w.BoundState(1, -2.0, 2.0).Soft(0.0, 0.0);
    if (bad == 1) w.BoundPath(0, -5.0, 5.0).BackOff(-0.1);
    try {
      Solver s(PendulumTracking{}, w, Options());
      FAIL() << (bad == 0 ? "soft weights 0, 0 accepted" : "a negative margin accepted");
    } catch (const std::invalid_argument& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(bad == 0 ? "state bound 1" : "path bound 0"), std::string::npos) << m;
      EXPECT_NE(m.find(bad == 0 ? "soft weights" : "margin"), std::string::npos) << m;
    }
  }
  Solver s(PendulumTracking{}, Rows(), Options());
  EXPECT_THROW(s.SetParameter(kN + 1, Eigen::Matrix<double, 1, 1>(0.0)), std::out_of_range);
  EXPECT_THROW(s.SetInitialGuess(std::vector<Eigen::Vector2d>(3), std::vector<Eigen::Matrix<double, 1, 1>>(2)),
               std::invalid_argument);
}

}  // namespace
}  // namespace nmpc
