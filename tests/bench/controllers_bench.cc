// Per-control-step latency of the paper's controllers on the paper scenario.
//
//   build/tests/bench/nmpc_bench                      (scripts/bench.sh)
//   build/tests/bench/nmpc_bench "closed loop" -c nmpc_rti     one controller
//
// Each benchmark replays the states of a recorded closed-loop run (20 %
// mismatch), so warm starts see what they see in the loop. Catch2 reports the
// mean over its samples; the "closed loop" section prints the median, p99 and
// max of the per-step times of whole 1000-step runs, the figure the targets
// are stated in, and the median of the feedback phase alone (the real-time
// iterations' time from measured state to torque), in both scenarios.
#define CATCH_CONFIG_MAIN
#define CATCH_CONFIG_ENABLE_BENCHMARKING
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <chrono>

#include "common/recorded_qps.h"
#include "common/machine.h"
#include "nmpc/control/box_qp.h"
#include "nmpc/sim/paper_scenario.h"
#ifdef NMPC_HAVE_IPOPT
#include "common/quadratic_problem.h"
#include "nmpc/ipopt/ipopt_nmpc.h"
#include "nmpc/ipopt/ocp_ipopt_nmpc.h"
#endif

namespace {

using nmpc::TwoLinkArm;

struct Recording {
  std::vector<Eigen::Vector4d> states;
  std::vector<nmpc::ReferencePreview<TwoLinkArm>> previews;
};

const TwoLinkArm& Nominal() {
  static const TwoLinkArm arm(nmpc::TwoLinkArmParameters().Scaled(0.2));
  return arm;
}

// The paper scenario's four GPs (1000 points each) at 20 % mismatch, and
// their 150-point subsets for the *_sparse controllers.
const nmpc::ArmGpModels& Gps(bool sparse) {
  static const nmpc::ArmGpModels full = [] {
    auto m = nmpc::TrainArmGps(
        nmpc::CollectArmTrainingData(TwoLinkArm(), Nominal(), nmpc::ExcitationOptions{}),
        nmpc::PaperGpOptions());
    std::printf("trained the four GPs (1000 points each) in %.2f s\n", m.training_seconds);
    return m;
  }();
  static const nmpc::ArmGpModels subset = full.Sparse(150);
  return sparse ? subset : full;
}

std::unique_ptr<nmpc::Controller<TwoLinkArm>> Make(const std::string& name,
                                                   const Eigen::VectorXd& limit = {}) {
#ifdef NMPC_HAVE_IPOPT
  if (name == "ipopt_nmpc_condensed") {
    // The paper-specific single shooting (scenario word `condensed`).
    nmpc::IpoptNmpcOptions o;
    o.torque_limit = limit;
    o.transcription = nmpc::IpoptNmpcOptions::Transcription::kCondensed;
    return std::make_unique<nmpc::IpoptNmpc<TwoLinkArm>>(Nominal(), o);
  }
  if (name == "ipopt_nmpc" || name == "ipopt_nmpc_ocp" || name == "ipopt_nmpc_ocp_exact") {
    // nmpc_compare's default: the OCP layer's problem by OcpIpopt's
    // condensed transcription; or by multiple shooting (sparse).
    nmpc::IpoptNmpcOptions o;
    o.torque_limit = limit;
    o.exact_hessian = name == "ipopt_nmpc_ocp_exact";
    if (name != "ipopt_nmpc") {
      o.transcription = nmpc::IpoptNmpcOptions::Transcription::kMultipleShooting;
    }
    return std::make_unique<nmpc::OcpIpoptNmpc<TwoLinkArm>>(Nominal(), o);
  }
#endif
  const bool gps = nmpc::NeedsGps(name);
  return nmpc::MakeArmController(name, Nominal(), gps ? &Gps(nmpc::IsSparse(name)) : nullptr,
                                 limit);
}

std::vector<std::string> Names() {
  std::vector<std::string> names = nmpc::ArmControllerNames();
#ifdef NMPC_HAVE_IPOPT
  names.push_back("ipopt_nmpc");
  names.push_back("ipopt_nmpc_condensed");
  names.push_back("ipopt_nmpc_ocp");
  names.push_back("ipopt_nmpc_ocp_exact");
#endif
  return names;
}

Recording Record(const std::string& name) {
  auto c = Make(name);
  nmpc::ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), nmpc::PaperReference(),
                                    nmpc::PaperLoopOptions());
  const auto& run = loop.Run(c.get());
  Recording r;
  const auto ref = nmpc::PaperReference();
  for (const auto& s : run.steps) {
    r.states.push_back(s.x);
    nmpc::ReferencePreview<TwoLinkArm> p(c->horizon() + 1);
    for (size_t j = 0; j < p.size(); ++j) p[j] = ref.Sample(s.t + 0.01 * j);
    r.previews.push_back(p);
  }
  return r;
}

}  // namespace

TEST_CASE("control step", "[controllers]") {
  for (const std::string& name : Names()) {
    DYNAMIC_SECTION(name) {
      const Recording rec = Record(name);
      auto c = Make(name);
      size_t k = 0;
      Eigen::Vector2d tau;
      BENCHMARK(name + " step") {
        if (k == rec.states.size()) {
          k = 0;
          c->Reset();
        }
        const auto s = c->Step(rec.states[k], rec.previews[k], &tau);
        ++k;
        return s.linearizations + tau[0];
      };
    }
  }
}

TEST_CASE("closed loop", "[controllers]") {
  static bool printed = false;
  if (!printed) {
    printed = true;
    std::printf("\nmachine: %s, %u hardware threads\n", nmpc::testing::CpuName().c_str(),
                std::max(1u, std::thread::hardware_concurrency()));
    std::printf("per control step over 5 runs of 1000 steps, 20%% mismatch (us):\n");
    std::printf("%-15s %-22s %9s %9s %9s %9s %9s %7s\n", "scenario", "", "median", "mean",
                "p99", "max", "feedback", "iters");
    std::printf("(iters: linearisations a step; for ipopt_* Ipopt's iterations, for mpc_* "
                "box-QP iterations)\n");
  }
  for (const std::string scenario : {"paper", "torque_limited"}) {
    for (const std::string& name : Names()) {
      DYNAMIC_SECTION(name << " " << scenario) {
        std::vector<double> medians, feedback;
        nmpc::TimingStats worst;
        double mean = 0.0, iters = 0.0;
        int failures = 0;
        auto c = Make(name, nmpc::ScenarioTorqueLimit(scenario));
        nmpc::ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), nmpc::PaperReference(),
                                          nmpc::ScenarioLoopOptions(scenario));
        for (int rep = 0; rep < 5; ++rep) {
          const auto& run = loop.Run(c.get());
          medians.push_back(run.control_ms.median);
          feedback.push_back(run.feedback_ms.median);
          mean += run.control_ms.mean / 5;
          iters = run.linearizations_mean + run.ipopt_iterations_mean;
          if (iters == 0.0) iters = run.qp_iterations_mean;
          failures += run.failures;
          worst.p99 = std::max(worst.p99, run.control_ms.p99);
          worst.max = std::max(worst.max, run.control_ms.max);
        }
        std::sort(medians.begin(), medians.end());
        std::sort(feedback.begin(), feedback.end());
        std::printf("%-15s %-22s %9.2f %9.2f %9.2f %9.2f %9.2f %7.2f\n", scenario.c_str(),
                    name.c_str(), 1e3 * medians[2], 1e3 * mean, 1e3 * worst.p99,
                    1e3 * worst.max, 1e3 * feedback[2], iters);
        CHECK(failures == 0);
      }
    }
  }
}

TEST_CASE("torque-constrained QP", "[qp]") {
  // The hybrid MPC's QPs in torque coordinates (20 variables, box bounds)
  // from a torque-limited run at 30 % mismatch, each solved cold by the
  // box QP and by Ipopt (MUMPS, exact Hessian, tol 1e-8).
  const std::vector<nmpc::testing::RecordedQp> qps = nmpc::testing::RecordHybridMpcQps(0.3);
  using Clock = std::chrono::steady_clock;
  std::vector<double> box_us, ipopt_us;
  double worst_value = 0.0;
  nmpc::BoxQp box(static_cast<int>(qps[0].g.size()));
#ifdef NMPC_HAVE_IPOPT
  nmpc::IpoptOptions o;
  o.warm_start = false;
  nmpc::IpoptSolver ipopt(static_cast<int>(qps[0].g.size()), o);
#endif
  for (const auto& qp : qps) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(qp.g.size());
    const auto t0 = Clock::now();
    box.Solve(qp.H, qp.g, qp.lo, qp.hi, &d);
    box_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
#ifdef NMPC_HAVE_IPOPT
    nmpc::testing::QuadraticProblem problem(&qp);
    Eigen::VectorXd e = Eigen::VectorXd::Zero(qp.g.size());
    const auto t1 = Clock::now();
    ipopt.Solve(&problem, qp.lo, qp.hi, &e);
    ipopt_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t1).count());
    double fb = 0.0, fi = 0.0;
    problem.Evaluate(d, &fb, nullptr, nullptr);
    problem.Evaluate(e, &fi, nullptr, nullptr);
    worst_value = std::max(worst_value, (fb - fi) / (1.0 + std::abs(fb)));
#endif
  }
  std::printf("\nhybrid MPC torque-constrained QPs (%zu, 20 variables), median per solve:\n",
              qps.size());
  std::printf("  box QP (projected Newton)  %9.2f us\n", nmpc::ComputeTimingStats(box_us).median);
  if (!ipopt_us.empty()) {
    std::printf("  Ipopt 3.11 + MUMPS         %9.2f us  (box QP value - Ipopt's <= %.1e relative)\n",
                nmpc::ComputeTimingStats(ipopt_us).median, worst_value);
  }
  CHECK(!qps.empty());
}
