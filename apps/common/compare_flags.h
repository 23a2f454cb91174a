// nmpc_compare's command line, apart from the program so that the fuzz
// target of the command-line parsers (fuzz/) parses exactly the same flags.
#ifndef NMPC_APPS_COMMON_COMPARE_FLAGS_H_
#define NMPC_APPS_COMMON_COMPARE_FLAGS_H_

#include <exception>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli.h"

namespace nmpc::apps {

// The flags that override a scenario file's value are applied only when
// given (Given(app, "--gp-seed")); their defaults here are the shipped files'.
struct CompareFlags {
  std::vector<std::string> controllers;  // default: set by the caller
  std::vector<double> mismatches = {0.1, 0.2, 0.3};  // overrides the files' trials
  std::string out = "results";
  // Shipped scenario names (<scenario_dir>/<name>.yaml) or paths to .yaml files.
  std::vector<std::string> scenarios = {"paper", "torque_limited"};
  std::string scenario_dir;  // default: set by the caller
  double duration = 10.0;    // overrides
  bool no_plots = false;
  std::string gp_dir;  // empty: <out>/gp_models
  unsigned gp_seed = 1;      // overrides
  int sparse_points = 150;   // overrides
  bool retrain = false;
  bool ard = true;           // overrides
  // Monte-Carlo sweep: draws (0: none), seed, threads (0: all cores), and
  // the part "I/N" (I in 0..N-1) of the draws this process runs.
  int sweep = 0;
  unsigned long long seed = 1;
  int threads = 0;
  std::string shard = "0/1";
  // The merge subcommand: shard output folders (or their sweep_runs.csv).
  std::vector<std::string> merge_inputs;
  std::string merge_out = "results";
};

// "I/N" with 0 <= I < N; false otherwise.
inline bool ParseShard(const std::string& text, int* index, int* count) {
  const size_t slash = text.find('/');
  if (slash == std::string::npos || slash == 0 || slash + 1 == text.size()) return false;
  try {
    size_t a = 0, b = 0;
    const int i = std::stoi(text.substr(0, slash), &a);
    const int n = std::stoi(text.substr(slash + 1), &b);
    if (a != slash || b != text.size() - slash - 1 || i < 0 || n < 1 || i >= n) return false;
    *index = i;
    *count = n;
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

inline bool Given(const CLI::App& app, const std::string& flag) { return app.count(flag) > 0; }

// Adds the flags to `app`, bound to *f; `known` are the controllers that
// --controllers accepts.
inline void AddCompareFlags(CLI::App& app, const std::vector<std::string>& known,
                            CompareFlags* f) {
  app.add_option("--controllers", f->controllers, "comma list of controllers")
      ->delimiter(',')
      ->check(CLI::IsMember(known))
      ->capture_default_str();
  app.add_option("--mismatch", f->mismatches, "comma list of model mismatch delta (> -1)")
      ->delimiter(',')
      ->check(Finite())
      ->check(CLI::Range(-0.9, 10.0))
      ->capture_default_str();
  app.add_option("--out", f->out, "output folder")->capture_default_str();
  app.add_option("--scenario", f->scenarios,
                 "comma list of scenarios: names in --scenario-dir or paths to .yaml files")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--scenario-dir", f->scenario_dir, "folder of the shipped scenario files")
      ->capture_default_str();
  app.add_option("--duration", f->duration, "simulated seconds per run")
      ->check(Finite())
      ->check(CLI::Range(0.01, 3600.0))
      ->capture_default_str();
  app.add_flag("--no-plots", f->no_plots, "write the CSVs only");
  app.add_option("--gp-dir", f->gp_dir, "folder of saved GP models (default <out>/gp_models)");
  app.add_option("--gp-seed", f->gp_seed, "seed of the GP excitation run")
      ->capture_default_str();
  app.add_option("--sparse-points", f->sparse_points, "points of the *_sparse GPs")
      ->check(CLI::Range(3, 1000))
      ->capture_default_str();
  app.add_flag("--retrain", f->retrain, "train the GPs even when saved ones exist");
  app.add_flag("--ard,!--isotropic", f->ard,
               "one length scale per GP input (default) or one for all (the paper's)");
  app.add_option("--sweep", f->sweep,
                 "run every controller on this many random mismatch draws (0: the trials)")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  app.add_option("--seed", f->seed, "seed of the sweep's draws")->capture_default_str();
  app.add_option("--threads", f->threads, "threads of the sweep (0: every core)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app.add_option("--shard", f->shard, "run the I-th of N parts of the sweep's draws (0 <= I < N)")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            int i = 0, n = 0;
            return ParseShard(text, &i, &n) ? "" : "'" + text + "' is not I/N with 0 <= I < N";
          },
          "I/N", "Shard"))
      ->capture_default_str();
  CLI::App* merge = app.add_subcommand(
      "merge", "merge the sweep_runs.csv of shards into one sweep_runs.csv and sweep_summary.csv");
  merge->add_option("inputs", f->merge_inputs, "shard output folders or sweep_runs.csv files")
      ->required();
  merge->add_option("--out", f->merge_out, "output folder")->capture_default_str();
  merge->add_flag("--no-plots", f->no_plots, "write the CSVs only");
}

}  // namespace nmpc::apps

#endif  // NMPC_APPS_COMMON_COMPARE_FLAGS_H_
