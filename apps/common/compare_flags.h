// nmpc_compare's command line, apart from the program so that the fuzz
// target of the command-line parsers (fuzz/) parses exactly the same flags.
#ifndef NMPC_APPS_COMMON_COMPARE_FLAGS_H_
#define NMPC_APPS_COMMON_COMPARE_FLAGS_H_

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli.h"

namespace nmpc::apps {

struct CompareFlags {
  std::vector<std::string> controllers;  // default: set by the caller
  std::vector<double> mismatches = {0.1, 0.2, 0.3};
  std::string out = "results";
  std::vector<std::string> scenarios = {"paper", "torque_limited"};
  double duration = 10.0;
  bool no_plots = false;
  std::string gp_dir;  // empty: <out>/gp_models
  unsigned gp_seed = 1;
  int sparse_points = 150;
  bool retrain = false;
  bool ard = true;
};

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
  app.add_option("--scenario", f->scenarios, "comma list of scenarios")
      ->delimiter(',')
      ->check(CLI::IsMember({"paper", "torque_limited"}))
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
}

}  // namespace nmpc::apps

#endif  // NMPC_APPS_COMMON_COMPARE_FLAGS_H_
