// How the paper's NMPC step grows with the horizon: the condensed
// single-shooting GaussNewtonNmpc (dense Gauss-Newton system, its work cubic
// in the horizon) against the OCP layer's SQP on the stages (OcpNmpc: single
// shooting converged up to horizon 40, else multiple shooting) with its QPs
// by the Riccati recursion (linear) or condensed (the dense QP
// in the inputs, cubic), converged and real-time iteration,
// without and with the torque limits. Paper scenario at delta = 0.1, 1000
// closed-loop steps per run; medians per step (and of the real-time
// iterations' feedback phase), the best of `passes` runs.
//
//   build/tests/bench/nmpc_horizon_bench [--passes 2] [--steps 1000] [--horizons 10,20,40,80]
//   (scripts/bench.sh runs it)
//
// One configuration, one line (for callgrind: each controller's count on
// its own), at each horizon of --horizons:
//   build/tests/bench/nmpc_horizon_bench --one SOLVER,MODE,SCENARIO
//   SOLVER condensed | riccati | condensed_qp, MODE converged | rti,
//   SCENARIO paper | torque_limited
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "common/machine.h"
#include "nmpc/control/gauss_newton_nmpc.h"
#include "nmpc/control/ocp_nmpc.h"
#include "nmpc/sim/paper_scenario.h"

namespace {

using nmpc::TwoLinkArm;

struct Timing {
  double median_us = 0.0, feedback_us = 0.0, iterations = 0.0;
  double rmse_q1 = 0.0;
};

// kCondensed: GaussNewtonNmpc; kRiccati, kCondensedQp: OcpNmpc with each
// QP by the Riccati recursion or condensed (SqpOptions::condensing).
enum class Solver { kCondensed, kRiccati, kCondensedQp };

Timing Measure(Solver solver, bool rti, bool limited, int horizon, int steps, int passes) {
  const TwoLinkArm nominal(nmpc::TwoLinkArmParameters().Scaled(0.1));
  const char* scenario = limited ? "torque_limited" : "paper";
  nmpc::ClosedLoopOptions<TwoLinkArm> lo = nmpc::ScenarioLoopOptions(scenario);
  lo.steps = steps;
  nmpc::ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), nmpc::PaperReference(), lo);
  nmpc::GaussNewtonNmpcOptions o;
  o.horizon = horizon;
  o.real_time_iteration = rti;
  o.torque_limit = nmpc::ScenarioTorqueLimit(scenario);
  o.condensed_qp = solver == Solver::kCondensedQp;
  std::unique_ptr<nmpc::Controller<TwoLinkArm>> c;
  if (solver != Solver::kCondensed) {
    c = std::make_unique<nmpc::OcpNmpc<TwoLinkArm>>(nominal, o);
  } else {
    c = std::make_unique<nmpc::GaussNewtonNmpc<TwoLinkArm>>(nominal, o);
  }
  Timing best;
  best.median_us = 1e300;
  for (int p = 0; p < passes; ++p) {
    const auto& run = loop.Run(c.get());
    if (1e3 * run.control_ms.median < best.median_us) {
      best.median_us = 1e3 * run.control_ms.median;
      best.feedback_us = 1e3 * run.feedback_ms.median;
      best.iterations = run.linearizations_mean;
      best.rmse_q1 = run.rmse[0];
    }
  }
  return best;
}

// "SOLVER,MODE,SCENARIO" of --one; false when a word is unknown.
bool ParseOne(const std::string& spec, Solver* solver, bool* rti, bool* limited) {
  // Exactly two commas (so "a,b,c," too is refused), then three words.
  if (std::count(spec.begin(), spec.end(), ',') != 2) return false;
  std::stringstream ss(spec);
  std::string w[3];
  for (std::string& x : w) {
    if (!std::getline(ss, x, ',')) return false;
  }
  if (w[0] == "condensed") *solver = Solver::kCondensed;
  else if (w[0] == "riccati") *solver = Solver::kRiccati;
  else if (w[0] == "condensed_qp") *solver = Solver::kCondensedQp;
  else return false;
  if (w[1] != "converged" && w[1] != "rti") return false;
  if (w[2] != "paper" && w[2] != "torque_limited") return false;
  *rti = w[1] == "rti";
  *limited = w[2] == "torque_limited";
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  int passes = 2, steps = 1000;
  std::vector<int> horizons = {10, 20, 40, 80};
  std::string one;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--passes")) passes = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--one")) one = argv[i + 1];
    else if (!std::strcmp(argv[i], "--steps")) steps = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--horizons")) {
      horizons.clear();
      std::stringstream ss(argv[i + 1]);
      std::string h;
      while (std::getline(ss, h, ',')) horizons.push_back(std::atoi(h.c_str()));
    } else {
      std::fprintf(stderr, "unknown flag %s\n", argv[i]);
      return 2;
    }
  }
  if ((argc - 1) % 2 != 0 || passes < 1 || steps < 10 || horizons.empty() ||
      *std::min_element(horizons.begin(), horizons.end()) < 1) {
    std::fprintf(stderr, "usage: nmpc_horizon_bench [--passes N>=1] [--steps N>=10] [--horizons 10,20,...] "
                 "[--one condensed|riccati|condensed_qp,converged|rti,paper|torque_limited]\n");
    return 2;
  }
  if (!one.empty()) {
    Solver solver;
    bool rti = false, limited = false;
    if (!ParseOne(one, &solver, &rti, &limited)) {
      std::fprintf(stderr, "--one: '%s' is not SOLVER,MODE,SCENARIO (condensed|riccati|condensed_qp, "
                   "converged|rti, paper|torque_limited)\n", one.c_str());
      return 2;
    }
    for (int n : horizons) {
      const Timing t = Measure(solver, rti, limited, n, steps, passes);
      std::printf("%s horizon %d: median %.1f us, feedback %.2f us, %.2f iterations, rmse_q1 %.9f\n",
                  one.c_str(), n, t.median_us, t.feedback_us, t.iterations, t.rmse_q1);
    }
    return 0;
  }
  std::printf("machine: %s; paper scenario, delta = 0.1, %d steps, best median of %d passes\n",
              nmpc::testing::CpuName().c_str(), steps, passes);
  for (bool limited : {false, true}) {
    std::printf("\n%s\n", limited ? "torque-limited (|tau1| <= 25, |tau2| <= 7 N m)" : "unconstrained");
    std::printf("| horizon | condensed nmpc | ocp nmpc (Riccati) | ocp nmpc (condensed QP) | "
                "condensed nmpc_rti (feedback) | ocp nmpc_rti (feedback) | ocp nmpc_rti, condensed QP "
                "(feedback) |\n");
    std::printf("|---|---|---|---|---|---|---|\n");
    std::vector<double> ocp_conv, ocp_rti;
    for (int n : horizons) {
      const Timing a = Measure(Solver::kCondensed, false, limited, n, steps, passes);
      const Timing b = Measure(Solver::kRiccati, false, limited, n, steps, passes);
      const Timing e = Measure(Solver::kCondensedQp, false, limited, n, steps, passes);
      const Timing c = Measure(Solver::kCondensed, true, limited, n, steps, passes);
      const Timing d = Measure(Solver::kRiccati, true, limited, n, steps, passes);
      const Timing f = Measure(Solver::kCondensedQp, true, limited, n, steps, passes);
      std::printf("| %d | %.1f us (%.2f it) | %.1f us (%.2f it) | %.1f us (%.2f it) | %.1f us (%.2f) "
                  "| %.1f us (%.2f) | %.1f us (%.2f) |\n",
                  n, a.median_us, a.iterations, b.median_us, b.iterations, e.median_us,
                  e.iterations, c.median_us, c.feedback_us, d.median_us, d.feedback_us,
                  f.median_us, f.feedback_us);
      for (const Timing* t : {&b, &e}) {
        if (std::abs(a.rmse_q1 - t->rmse_q1) > 1e-5) {
          std::printf("  (closed loops differ: rmse_q1 %.6f vs %.6f)\n", a.rmse_q1, t->rmse_q1);
        }
      }
      ocp_conv.push_back(b.median_us);
      ocp_rti.push_back(d.median_us);
    }
    for (size_t i = 1; i < horizons.size(); ++i) {
      std::printf("growth %d -> %d: ocp nmpc x%.2f, ocp nmpc_rti x%.2f (horizon x%.2f)\n",
                  horizons[i - 1], horizons[i], ocp_conv[i] / ocp_conv[i - 1],
                  ocp_rti[i] / ocp_rti[i - 1],
                  static_cast<double>(horizons[i]) / horizons[i - 1]);
    }
  }
  return 0;
}
