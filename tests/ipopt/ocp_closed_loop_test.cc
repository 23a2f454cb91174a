// SimulateOcpLoop (sim/ocp_closed_loop.h) with each solver of the ocp layer
// on one problem: the SQP, its real-time iteration and Ipopt drive a plant
// of its own type (the pendulum behind an actuator lag the problem does not
// model) along a recorded reference, the loop's parameter source. Also: the
// prediction step checked against the period, Ipopt's safe command, and a
// terminal constraint solved by the SQP and by Ipopt to the same point.
#include "nmpc/sim/ocp_closed_loop.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/pendulum_problem.h"
#include "nmpc/ipopt/ocp_ipopt.h"
#include "nmpc/ocp/sqp_solver.h"

namespace nmpc {
namespace {

using Input1 = Eigen::Matrix<double, 1, 1>;
using Param1 = Eigen::Matrix<double, 1, 1>;
constexpr int kN = 20;
constexpr double kDt = 0.05;

// The problem with its prediction step declared (the loop checks it).
struct TimedPendulum : PendulumTracking {
  double dt() const { return model.discretization.dt; }
};

OcpConstraints<TimedPendulum> Bounds() {
  OcpConstraints<TimedPendulum> c;
  c.BoundInput(0, -8.0, 8.0);
  c.BoundState(1, -4.0, 4.0);
  return c;
}

// The plant: the same pendulum, but the torque it feels lags the command
// (tau' = (u - tau) / 0.03 s), in 10 substeps a period; its torque is its
// own state, hidden from the controller.
class LaggedPendulum {
 public:
  bool operator()(const Eigen::Vector2d& x, const Input1& u, Eigen::Vector2d* next) {
    const double h = kDt / 10;
    *next = x;
    for (int i = 0; i < 10; ++i) {
      torque_ += (u[0] - torque_) * (1.0 - std::exp(-h / 0.03));
      if (!Discretize(Pendulum{}, {h, 1, IntegrationMethod::kRk4}, next->data(), &torque_,
                      next->data())) {
        return false;
      }
    }
    return true;
  }

 private:
  double torque_ = 0.0;
};

// A recorded reference: an angle every 0.05 s over [0, 3] s (0, then a step
// to 1 rad at 0.5 s, eased over 0.25 s), linear in between, no value after
// its end. It notes every (t, stage) it is asked for.
class RecordedReference {
 public:
  RecordedReference() {
    for (int i = 0; i <= 60; ++i) {
      const double t = i * kDt, s = std::clamp((t - 0.5) / 0.25, 0.0, 1.0);
      samples_.push_back(s * s * (3.0 - 2.0 * s));
    }
  }
  double At(double t) const {
    const double f = t / kDt;
    const int i = std::min(static_cast<int>(f), static_cast<int>(samples_.size()) - 2);
    const double a = f - i;
    return (1.0 - a) * samples_[i] + a * samples_[i + 1];
  }
  bool operator()(double t, int stage, Param1* p) {
    asked.push_back({t, static_cast<double>(stage)});
    if (t > (samples_.size() - 1) * kDt + 1e-9) return false;
    (*p)[0] = At(t);
    return true;
  }
  std::vector<std::array<double, 2>> asked;

 private:
  std::vector<double> samples_;
};

OcpFallback Hold(double u) {
  return [u](const double*, double* out) {
    out[0] = u;
    return true;
  };
}

template <class Solver>
auto RunLoop(Solver* solver, RecordedReference* reference, int steps) {
  OcpLoopOptions loop;
  loop.dt = kDt;
  loop.steps = steps;
  LaggedPendulum plant;
  return SimulateOcpLoop(solver, plant, *reference, Eigen::Vector2d(0.0, 0.0), loop);
}

TEST(OcpClosedLoop, SqpRealTimeAndIpoptTrackARecordedReferenceOnAPlantOfTheirOwn) {
  // Steps 0 .. 40 have the whole preview (t_k + N dt <= 3 s); 41 .. 49 do not.
  constexpr int kSteps = 50, kCovered = 41;
  SqpOptions so;
  so.horizon = kN;
  so.max_iterations = 100;
  so.fallback = Hold(0.25);
  SqpSolver<TimedPendulum> sqp(TimedPendulum{}, Bounds(), so);
  RecordedReference ref_sqp;
  const auto r_sqp = RunLoop(&sqp, &ref_sqp, kSteps);

  SqpOptions ro = so;
  ro.real_time_iteration = true;
  SqpSolver<TimedPendulum> rti(TimedPendulum{}, Bounds(), ro);
  RecordedReference ref_rti;
  const auto r_rti = RunLoop(&rti, &ref_rti, kSteps);

  OcpIpoptOptions io;
  io.horizon = kN;
  io.ipopt.numeric_options["bound_relax_factor"] = 0.0;  // the bounds exactly, as the SQP
  io.fallback = Hold(0.25);
  OcpIpopt<TimedPendulum> ipopt(TimedPendulum{}, Bounds(), io);
  RecordedReference ref_ip;
  const auto r_ip = RunLoop(&ipopt, &ref_ip, kSteps);

  for (const auto* r : {&r_sqp, &r_rti, &r_ip}) {
    ASSERT_EQ(static_cast<int>(r->steps.size()), kSteps);
    EXPECT_FALSE(r->plant_failed);
    EXPECT_TRUE(r->prediction_step_checked);
    EXPECT_EQ(r->failures, kSteps - kCovered);
  }
  // The source was asked, at each covered step k, for stage j at k dt + j dt.
  ASSERT_GE(ref_sqp.asked.size(), static_cast<size_t>(kCovered * (kN + 1)));
  for (int k = 0; k < kCovered; ++k) {
    for (int j = 0; j <= kN; ++j) {
      const auto& a = ref_sqp.asked[k * (kN + 1) + j];
      ASSERT_NEAR(a[0], (k + j) * kDt, 1e-12) << k << " " << j;
      ASSERT_EQ(a[1], j);
    }
  }
  double worst_sqp_ipopt = 0.0, worst_rti = 0.0;
  for (int k = 0; k < kSteps; ++k) {
    const auto &s = r_sqp.steps[k], &t = r_rti.steps[k], &i = r_ip.steps[k];
    if (k < kCovered) {
      ASSERT_EQ(s.summary.status, Status::kConverged) << k << " " << s.summary.BriefReport();
      ASSERT_EQ(i.summary.status, Status::kConverged) << k << " " << i.summary.BriefReport();
      ASSERT_FALSE(IsFailure(t.summary.status)) << k << " " << t.summary.BriefReport();
      // The converged solvers give the same command to their tolerances.
      worst_sqp_ipopt = std::max(worst_sqp_ipopt, std::abs(s.u[0] - i.u[0]));
      worst_rti = std::max(worst_rti, std::abs(s.x[0] - t.x[0]));
      EXPECT_LE(std::abs(s.u[0]), 8.0);
    } else {
      // No preview: each says so and holds the fallback.
      for (const auto* step : {&s, &t, &i}) {
        EXPECT_EQ(step->summary.status, Status::kInvalidInput) << k;
        EXPECT_STREQ(step->summary.message, "the parameter source had no value for this step");
        EXPECT_EQ(step->u[0], 0.25) << k;
      }
    }
  }
  // Measured 2.4e-8: Ipopt's and the SQP's tolerances.
  EXPECT_LE(worst_sqp_ipopt, 1e-6);
  // The real-time iteration follows the converged loop (a step of 1 rad;
  // measured 0.044 rad apart at worst, in the step).
  EXPECT_LE(worst_rti, 0.1);
  // Tracking, through the unmodelled lag: settled by t = 1.5 s, 0.096 rad
  // past the reference (measured: the input's weight against gravity's
  // torque, a proportional controller's offset), and held.
  const double settled = r_sqp.steps[kCovered - 1].x[0];
  EXPECT_NEAR(settled, 1.0, 0.15);
  for (int k = 30; k < kCovered; ++k) {
    EXPECT_NEAR(r_sqp.steps[k].x[0], settled, 0.005) << k;
    EXPECT_NEAR(r_rti.steps[k].x[0], settled, 0.005) << k;
    EXPECT_NEAR(r_ip.steps[k].x[0], r_sqp.steps[k].x[0], 1e-6) << k;
  }
  std::printf("SQP against Ipopt: commands within %.2e; RTI's angle within %.2e of the SQP's\n",
              worst_sqp_ipopt, worst_rti);
}

TEST(OcpClosedLoop, ChecksThePredictionStepAgainstThePeriod) {
  SqpOptions so;
  so.horizon = 5;
  OcpLoopOptions loop;
  loop.dt = 0.1;  // the problem predicts 0.05 s a stage
  loop.steps = 3;
  LaggedPendulum plant;
  SqpSolver<TimedPendulum> sqp(TimedPendulum{}, Bounds(), so);
  try {
    SimulateOcpLoop(&sqp, plant, NoParameters(), Eigen::Vector2d::Zero(), loop);
    FAIL() << "a prediction step of 0.05 s accepted for a period of 0.1 s";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("0.050000"), std::string::npos) << m;
    EXPECT_NE(m.find("0.100000"), std::string::npos) << m;
  }
  loop.allow_different_prediction_step = true;
  const auto allowed = SimulateOcpLoop(&sqp, plant, NoParameters(), Eigen::Vector2d::Zero(), loop);
  EXPECT_EQ(allowed.steps.size(), 3u);
  EXPECT_FALSE(allowed.prediction_step_checked);
  // A problem without dt(): nothing to check, and the result says so.
  loop.allow_different_prediction_step = false;
  SqpSolver<PendulumTracking> untimed(PendulumTracking{}, OcpConstraints<PendulumTracking>{}, so);
  auto untimed_plant = [](const Eigen::Vector2d& x, const Input1& u, Eigen::Vector2d* next) {
    return Discretize(Pendulum{}, {0.1, 2, IntegrationMethod::kRk4}, x.data(), u.data(), next->data());
  };
  const auto r = SimulateOcpLoop(&untimed, untimed_plant, NoParameters(), Eigen::Vector2d::Zero(), loop);
  EXPECT_EQ(r.steps.size(), 3u);
  EXPECT_FALSE(r.prediction_step_checked);
  loop.dt = 0.0;
  EXPECT_THROW(SimulateOcpLoop(&sqp, plant, NoParameters(), Eigen::Vector2d::Zero(), loop),
               std::invalid_argument);
}

TEST(OcpIpoptSafeCommand, ClippedSolutionOrFallbackOrTheShiftedStart) {
  OcpIpoptOptions io;
  io.horizon = kN;
  OcpIpopt<TimedPendulum> plain(TimedPendulum{}, Bounds(), io);
  EXPECT_EQ(plain.command()[0], 0.0);  // before any solve
  for (int k = 0; k <= kN; ++k) plain.SetParameter(k, Param1(1.5));
  const OcpSummary ok = plain.Solve(Eigen::Vector2d(-1.0, 0.0));
  ASSERT_EQ(ok.status, Status::kConverged) << ok.BriefReport();
  EXPECT_LE(std::abs(plain.command()[0]), 8.0);
  EXPECT_NEAR(plain.command()[0], plain.input(0)[0], 1e-6);  // within Ipopt's bound relaxation
  EXPECT_EQ(plain.command()[0], 8.0);  // far from the target: at the bound, exactly
  // Without a fallback a failed solve holds the start's first input: after
  // the shift, the old u_1, clipped.
  const double u1 = std::clamp(plain.input(1)[0], -8.0, 8.0);
  plain.ShiftWarmStart();
  const OcpSummary bad_x = plain.Solve(Eigen::Vector2d(NAN, 0.0));
  EXPECT_EQ(bad_x.status, Status::kInvalidInput);
  EXPECT_EQ(plain.command()[0], u1);
  // A non-finite parameter fails before Ipopt runs; the fallback's input,
  // clipped; the parameter set again, the solver runs again.
  io.fallback = Hold(20.0);
  OcpIpopt<TimedPendulum> held(TimedPendulum{}, Bounds(), io);
  for (int k = 0; k <= kN; ++k) held.SetParameter(k, Param1(0.5));
  held.SetParameter(7, Param1(NAN));
  const OcpSummary bad_p = held.Solve(Eigen::Vector2d(0.0, 0.0));
  EXPECT_EQ(bad_p.status, Status::kInvalidInput);
  EXPECT_STREQ(bad_p.message, "non-finite parameter");
  EXPECT_EQ(bad_p.evaluations, 0);  // Ipopt never ran
  EXPECT_EQ(held.command()[0], 8.0);
  held.SetParameter(7, Param1(0.5));
  EXPECT_EQ(held.Solve(Eigen::Vector2d(0.0, 0.0)).status, Status::kConverged);
  // Ipopt stopped by its own failure (a model that cannot be evaluated at
  // the start): the fallback again.
  TimedPendulum timed_failing;
  timed_failing.fail_above = true;
  OcpIpopt<TimedPendulum> broken(timed_failing, Bounds(), io);
  for (int k = 0; k <= kN; ++k) broken.SetParameter(k, Param1(0.5));
  const OcpSummary fail = broken.Solve(Eigen::Vector2d(2.5, 0.0));
  EXPECT_TRUE(IsFailure(fail.status)) << fail.BriefReport();
  EXPECT_EQ(broken.command()[0], 8.0);
}

// The pendulum with a terminal row h_N = x_N[0] (the final angle).
struct TerminalPendulum : PendulumTracking {
  static constexpr int kNhN = 1;
  template <typename T>
  bool TerminalConstraint(const T* x, const double*, T* h) const {
    h[0] = x[0];
    return true;
  }
};

TEST(OcpTerminalConstraint, SqpAndIpoptReachTheSamePointHardAndSoft) {
  // The target 1.5 rad; the final angle kept at most 1 rad: active. Soft,
  // with a linear weight below the hard row's multiplier, the row gives way.
  for (const bool soft : {false, true}) {
    OcpConstraints<TerminalPendulum> c;
    c.BoundInput(0, -8.0, 8.0);
    InequalityBound& row = c.BoundTerminal(0, -INFINITY, 1.0);
    if (soft) row.Soft(2.0, 10.0);
    SqpOptions so;
    so.horizon = kN;
    so.max_iterations = 200;
    SqpSolver<TerminalPendulum> sqp(TerminalPendulum{}, c, so);
    OcpIpoptOptions io;
    io.horizon = kN;
    io.hessian = OcpIpoptOptions::Hessian::kExact;
    io.ipopt.numeric_options["bound_relax_factor"] = 0.0;
    OcpIpopt<TerminalPendulum> ipopt(TerminalPendulum{}, c, io);
    for (int k = 0; k <= kN; ++k) {
      sqp.SetParameter(k, Param1(1.5));
      ipopt.SetParameter(k, Param1(1.5));
    }
    const Eigen::Vector2d x0(0.0, 0.0);
    const OcpSummary s = sqp.Solve(x0);
    const OcpSummary i = ipopt.Solve(x0);
    ASSERT_EQ(s.status, Status::kConverged) << soft << " " << s.BriefReport();
    ASSERT_EQ(i.status, Status::kConverged) << soft << " " << i.BriefReport();
    double dx = 0.0;
    for (int k = 0; k <= kN; ++k) dx = std::max(dx, (sqp.state(k) - ipopt.state(k)).lpNorm<Eigen::Infinity>());
    EXPECT_LE(dx, 1e-6) << soft;
    EXPECT_NEAR(s.cost, i.cost, 1e-8 * i.cost) << soft;
    // The upper side's multiplier, by each solver's own numbering.
    const double mu_sqp = sqp.inequality_multipliers(kN)(SqpSolver<TerminalPendulum>::kRowH, 1);
    const double mu_ip = ipopt.terminal_multiplier()[0];
    EXPECT_GT(mu_sqp, 0.1) << soft;
    EXPECT_NEAR(mu_sqp, mu_ip, 1e-5 * mu_ip) << soft;
    if (!soft) {
      EXPECT_NEAR(sqp.state(kN)[0], 1.0, 1e-8);
      EXPECT_EQ(s.max_soft_violation, 0.0);
    } else {
      // The slack: the final angle past 1 rad, the multiplier l1 + l2 s.
      const double over = sqp.state(kN)[0] - 1.0;
      EXPECT_GT(over, 1e-3);
      EXPECT_NEAR(s.max_soft_violation, over, 1e-8);
      EXPECT_NEAR(i.max_soft_violation, over, 1e-6);
      EXPECT_NEAR(mu_sqp, 2.0 + 10.0 * over, 1e-6);
      // Its complementarity counts the slack: small at the solution.
      EXPECT_LE(s.complementarity, 1e-6) << s.BriefReport();
      EXPECT_NE(s.BriefReport().find(" soft "), std::string::npos) << s.BriefReport();
    }
  }
}

}  // namespace
}  // namespace nmpc
