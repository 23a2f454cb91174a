// nmpc_compare's Monte-Carlo sweeps: every selected controller on N random
// mismatch draws of each scenario (the draw distribution: scenario_file.h),
// in parallel on all cores with oneTBB, and the merge of sweeps run in parts.
//
// Each draw d = 0 .. N-1 is one task: for each scenario, the nominal model
// DrawMismatch(plant, sweep, seed, d), its four GPs trained from the
// scenario's excitation run (when a gp_* controller is selected), and one
// closed-loop run of each controller. A task depends on (seed, d) alone, so
// the RMSE, torques, iterations and failures are identical whatever the
// number of threads or shards; only the measured control times vary.
//
// --shard I/N runs the draws d with d mod N = I. Outputs in --out:
//   sweep_runs.csv     one row per (scenario, draw, controller), numbers
//                      with 17 digits (they read back exactly)
//   sweep_summary.csv  per scenario, controller and metric (rmse_q1,
//                      rmse_q2, mean_ms, median_ms): runs, diverged runs,
//                      mean, sample std, 5/50/95 percentiles (metrics.h)
//   sweep_box.png      box plots of the RMSE and control time (gnuplot)
// `nmpc_compare merge` reads the sweep_runs.csv of the parts and writes the
// same three files as one run over all the draws.
#ifndef NMPC_APPS_SWEEP_H_
#define NMPC_APPS_SWEEP_H_

#include <string>
#include <vector>

#include "nmpc/sim/scenario_file.h"

namespace nmpc::apps {

struct SweepOptions {
  int draws = 100;
  unsigned long long seed = 1;
  int threads = 0;  // 0: every core
  int shard_index = 0, shard_count = 1;
  std::string out = "results";
  bool plots = true;
  std::vector<std::string> controllers;
};

// Exit status: 0 done, 1 a task failed (named on stderr; the other rows are
// written), 2 an output file cannot be written.
int RunSweep(const std::vector<ArmScenario>& scenarios, const SweepOptions& options);
// Exit status 2 for a missing or malformed input, a row given twice or
// inputs of different seeds.
int MergeSweeps(const std::vector<std::string>& inputs, const std::string& out, bool plots);

}  // namespace nmpc::apps

#endif  // NMPC_APPS_SWEEP_H_
