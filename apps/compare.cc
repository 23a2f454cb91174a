// nmpc_compare: the solver comparison on scenario files (scenarios/; the
// paper scenario and the torque-limited one of SCENARIO.md by default), and
// Monte-Carlo sweeps over random model mismatch (apps/sweep.h).
//
//   nmpc_compare [--scenario paper,torque_limited | --scenario my.yaml]
//                [--controllers pd_id,mpc,nmpc,gp_id,...] [--mismatch 0.1,0.2,0.3]
//                [--out results] [--duration 10] [--no-plots]
//                [--gp-dir DIR] [--gp-seed 1] [--sparse-points 150] [--retrain]
//   nmpc_compare --sweep 100 --seed 1 [--threads 0] [--shard I/N] ...
//   nmpc_compare merge --out DIR SHARD_DIR...
//
// Each scenario file gives the plant, the trials (model mismatch), the
// reference, timing, limits and every controller's options; --mismatch,
// --duration, --gp-seed, --sparse-points and --ard/--isotropic override the
// files' values when given. A file with the key `robot` is a URDF robot's
// scenario (scenarios/panda.yaml, chain_compare.cc); a run holds files of one
// kind. The gp_* controllers need the GPs of each trial (two per joint): loaded from --gp-dir (default <out>/gp_models) when saved there
// under the key <trial>_<hash of plant, nominal, excitation and GP options>,
// else collected, trained and saved there.
//
// Runs each controller at each trial, prints a table like the paper's
// Table II / Fig. 4, and writes to --out:
//   summary.csv                        one row per run (columns below)
//   trajectory_<controller>_<trial>.csv per run: t, q, q_ref, dq, tau, ms, status
//   (<scenario>_trajectory_... for scenarios other than paper)
//   rmse.png, tracking.png             gnuplot plots (when gnuplot is installed)
// Exit status: 0 done, 1 a run diverged, 2 bad command line, scenario file
// or output folder.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "common/cli.h"
#include "common/compare_flags.h"
#include "common/comparison.h"
#include "chain_compare.h"
#include "common/experiment.h"
#include "sweep.h"

namespace {

using nmpc::TwoLinkArm;
using nmpc::apps::MakeDirectory;

// A trial's title in the plots: "20% nominal model mismatch" for a uniform
// delta, else "mismatch <label>".
std::string TrialTitle(const nmpc::MismatchTrial& t) {
  if (std::isnan(t.delta)) return "mismatch " + t.label;
  return std::to_string(static_cast<int>(std::lround(t.delta * 100))) + "% nominal model mismatch";
}

// The two-link arm's experiment of a scenario file.
nmpc::apps::Experiment<TwoLinkArm> ArmExperiment(const nmpc::ArmScenario& s) {
  nmpc::apps::Experiment<TwoLinkArm> e{s.name, TwoLinkArm(s.plant), s.reference, s.loop};
  e.torque_limited = s.torque_limit.size() > 0;
  for (const nmpc::MismatchTrial& trial : s.trials) {
    const std::string label = std::isnan(trial.delta) ? trial.label : "delta" + trial.label;
    e.trials.push_back({trial.label, TrialTitle(trial), TwoLinkArm(trial.nominal),
                        nmpc::apps::GpKey(s, trial.nominal, label)});
  }
  e.gp_points = s.excitation.steps;
  e.sparse_points = s.sparse_points;
  e.train = [s](const nmpc::apps::Experiment<TwoLinkArm>::Trial& t) {
    return nmpc::apps::TrainGps(s, t.nominal.parameters());
  };
  e.make = [s](const std::string& name, const TwoLinkArm& model, const nmpc::ArmGpModels* gps) {
    return nmpc::apps::MakeController(name, model, gps, s);
  };
  return e;
}

// The scenario files, with the flags that override them applied.
// The files of URDF robots (nmpc::ChainScenario) go to *chains, unread: a
// run has scenarios of one kind, whose summary.csv has their joints' columns.
std::vector<nmpc::ArmScenario> LoadScenarios(const CLI::App& app,
                                             const nmpc::apps::CompareFlags& flags,
                                             std::vector<std::string>* chains) {
  using nmpc::apps::Given;
  std::vector<nmpc::ArmScenario> scenarios;
  for (const std::string& name : flags.scenarios) {
    const std::string path = nmpc::apps::ResolveScenarioPath(name, flags.scenario_dir);
    const std::string text = nmpc::ReadScenarioText(path);
    if (nmpc::IsChainScenario(text)) {
      chains->push_back(path);
      continue;
    }
    nmpc::ArmScenario s = nmpc::ParseArmScenario(text, path);
    for (const nmpc::ArmScenario& other : scenarios) {
      if (other.name == s.name) {
        throw nmpc::ScenarioError(name + ": a second scenario named '" + s.name + "'");
      }
    }
    if (Given(app, "--mismatch")) {
      nmpc::apps::MismatchLabels(flags);  // refuses two alike
      s.trials.clear();
      for (double delta : flags.mismatches) s.trials.push_back(nmpc::UniformTrial(s.plant, delta));
    }
    nmpc::apps::ApplyRunFlags(app, flags, s.name, s.loop.dt, &s.loop.steps, &s.excitation, &s.gp,
                              &s.sparse_points);
    scenarios.push_back(std::move(s));
  }
  if (!chains->empty() && !scenarios.empty()) {
    throw std::invalid_argument(
        "--scenario: " + chains->front() + " is a URDF robot's scenario and " +
        scenarios.front().name + " a two-link arm's: run them apart (their summary.csv columns "
        "differ)");
  }
  return scenarios;
}

}  // namespace

// The shipped scenario files: the installed ones (NMPC_INSTALLED_SCENARIO_DIR,
// relative to the installed program: ../share/nmpc/scenarios by default),
// else the source tree's scenarios/.
std::string ShippedScenarioDir() {
  std::error_code error;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", error);
  if (!error) {
    const std::filesystem::path installed = exe.parent_path() / NMPC_INSTALLED_SCENARIO_DIR;
    if (std::filesystem::is_directory(installed, error)) return installed.string();
  }
  return NMPC_SCENARIO_DIR;
}

int Run(int argc, char** argv) {
  CLI::App app{"Runs the paper's controllers on scenario files and compares them.",
               "nmpc_compare"};
  nmpc::apps::CompareFlags flags;
  flags.controllers = nmpc::apps::ControllerNames();  // all of them
  flags.scenario_dir = ShippedScenarioDir();
  nmpc::apps::AddCompareFlags(app, nmpc::apps::ControllerNames(), &flags);
  if (const auto status = nmpc::apps::Parse(app, argc, argv)) return *status;
  if (app.got_subcommand("merge")) {
    return nmpc::apps::MergeSweeps(flags.merge_inputs, flags.merge_out, !flags.no_plots);
  }
  if (flags.sweep == 0) {
    for (const char* flag : {"--seed", "--threads", "--shard"}) {
      if (nmpc::apps::Given(app, flag)) {
        std::fprintf(stderr, "nmpc_compare: %s is for sweeps: give --sweep N too\n", flag);
        return 2;
      }
    }
  }
  const std::vector<std::string>& controllers = flags.controllers;
  const std::string& out = flags.out;
  const bool no_plots = flags.no_plots, retrain = flags.retrain;
  std::string gp_dir = flags.gp_dir;
  std::string why;
  if (out.empty() || !MakeDirectory(out, &why)) {
    std::fprintf(stderr, "nmpc_compare: %s\n", out.empty() ? "--out is empty" : why.c_str());
    return 2;
  }
  std::vector<std::string> chains;
  const std::vector<nmpc::ArmScenario> scenarios = LoadScenarios(app, flags, &chains);
  if (flags.sweep > 0 && !chains.empty()) {
    std::fprintf(stderr, "nmpc_compare: --sweep draws the two-link arm's parameters; %s is a "
                 "URDF robot's scenario\n", chains.front().c_str());
    return 2;
  }
  if (flags.sweep > 0) {
    nmpc::apps::SweepOptions o;
    o.draws = flags.sweep;
    o.seed = flags.seed;
    o.threads = flags.threads;
    nmpc::apps::ParseShard(flags.shard, &o.shard_index, &o.shard_count);
    o.out = out;
    o.plots = !no_plots;
    o.controllers = controllers;
    return nmpc::apps::RunSweep(scenarios, o);
  }

  if (gp_dir.empty()) gp_dir = out + "/gp_models";
  if (nmpc::apps::AnyNeedsGps(controllers) && !MakeDirectory(gp_dir, &why)) {
    std::fprintf(stderr, "nmpc_compare: %s\n", why.c_str());
    return 2;
  }
  nmpc::apps::ComparisonOptions o{controllers, out, gp_dir, !no_plots, retrain};
  if (!chains.empty()) return nmpc::apps::RunChainComparison(chains, app, flags, o);
  std::vector<nmpc::apps::Experiment<TwoLinkArm>> experiments;
  for (const nmpc::ArmScenario& s : scenarios) experiments.push_back(ArmExperiment(s));
  return nmpc::apps::RunComparison(experiments, o);
}

// Anything thrown past the checks above (a model or option rejected by the
// library) is a bad input too: its message and exit status 2, never an abort.
int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "nmpc_compare: %s\n", e.what());
    return 2;
  }
}
