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
// files' values when given. The gp_* controllers need the four GPs of each
// trial: loaded from --gp-dir (default <out>/gp_models) when saved there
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
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/cli.h"
#include "common/compare_flags.h"
#include "common/experiment.h"
#include "sweep.h"

namespace {

using nmpc::TwoLinkArm;

struct RunRow {
  std::string scenario;
  std::string controller;
  std::string trial;  // the mismatch trial's label
  nmpc::ClosedLoopResult<TwoLinkArm> result;
};

using nmpc::apps::MakeDirectory;

bool WriteTrajectory(const std::string& path, const nmpc::ClosedLoopResult<TwoLinkArm>& r) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "t,q1,q2,q1_ref,q2_ref,dq1,dq2,tau1,tau2,control_ms,status,linearizations,"
               "qp_iterations,ipopt_iterations,evaluations\n");
  for (const auto& s : r.steps) {
    std::fprintf(f, "%.2f,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.6f,%s,%d,%d,%d,%d\n", s.t,
                 s.x[0], s.x[1], s.ref.q[0], s.ref.q[1], s.x[2], s.x[3], s.tau[0], s.tau[1],
                 s.control_ms, nmpc::StatusName(s.summary.status), s.summary.linearizations,
                 s.summary.qp_iterations, s.summary.ipopt_iterations, s.summary.evaluations);
  }
  return std::fclose(f) == 0;
}

// Files of a run: the paper scenario's keep the plain names.
std::string Prefix(const std::string& scenario) {
  return scenario == "paper" ? "" : scenario + "_";
}

bool WriteSummary(const std::string& path, const std::vector<RunRow>& rows) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f,
               "scenario,controller,mismatch,rmse_q1,rmse_q2,mean_ms,median_ms,p99_ms,max_ms,"
               "max_abs_tau1,max_abs_tau2,linearizations_mean,qp_iterations_mean,"
               "ipopt_iterations_mean,failures,feedback_median_ms\n");
  for (const RunRow& row : rows) {
    const auto& r = row.result;
    std::fprintf(f, "%s,%s,%s,%.12g,%.12g,%.6f,%.6f,%.6f,%.6f,%.9g,%.9g,%.4f,%.4f,%.4f,%d,%.6f\n",
                 row.scenario.c_str(), row.controller.c_str(), row.trial.c_str(),
                 r.rmse[0], r.rmse[1], r.control_ms.mean, r.control_ms.median, r.control_ms.p99,
                 r.control_ms.max, r.max_abs_tau[0], r.max_abs_tau[1], r.linearizations_mean,
                 r.qp_iterations_mean, r.ipopt_iterations_mean, r.failures, r.feedback_ms.median);
  }
  return std::fclose(f) == 0;
}

// A trial's title in the plots: "20% nominal model mismatch" for a uniform
// delta, else "mismatch <label>".
std::string TrialTitle(const nmpc::MismatchTrial& t) {
  if (std::isnan(t.delta)) return "mismatch " + t.label;
  return std::to_string(static_cast<int>(std::lround(t.delta * 100))) + "% nominal model mismatch";
}

// Gnuplot input: one block per trial of "controller rmse_q1 rmse_q2", and
// the script that draws <prefix>rmse.png (like the paper's Fig. 4) and
// <prefix>tracking.png for one scenario.
bool WritePlotScript(const std::string& out, const nmpc::ArmScenario& s,
                     const std::vector<std::string>& controllers, const std::vector<RunRow>& rows,
                     std::ofstream& gp) {
  const std::string& scenario = s.name;
  const std::string pre = Prefix(scenario);
  const size_t trials = s.trials.size();
  {
    std::ofstream dat(out + "/" + pre + "rmse.dat");
    for (const nmpc::MismatchTrial& t : s.trials) {
      dat << "# mismatch " << t.label << "\n";
      for (const RunRow& r : rows) {
        if (r.trial == t.label && r.scenario == scenario) {
          dat << r.controller << " " << r.result.rmse[0] << " " << r.result.rmse[1] << "\n";
        }
      }
      dat << "\n\n";
    }
    if (!dat) return false;
  }
  gp << "reset\nset terminal pngcairo size " << 420 * trials << ",420 font 'sans,10'\n"
     << "set termoption noenhanced\nset output '" << pre << "rmse.png'\n"
     << "set style data histograms\nset style histogram clustered gap 1\n"
     << "set style fill solid 0.8 border -1\nset boxwidth 0.9\nset grid ytics\n"
     << "set ylabel 'RMSE (rad)'\nset yrange [0:*]\nset xtics rotate by -30\n"
     << "set multiplot layout 1," << trials << "\n";
  for (size_t i = 0; i < trials; ++i) {
    gp << "set title '" << scenario << ": " << TrialTitle(s.trials[i]) << "'\n"
       << "plot '" << pre << "rmse.dat' index " << i << " using 2:xtic(1) title 'q1', '' index " << i
       << " using 3 title 'q2'\n";
  }
  gp << "unset multiplot\n";
  const std::string m = s.trials.back().label;
  gp << "set terminal pngcairo size 1200,800 font 'sans,10'\nset termoption noenhanced\n"
     << "set output '" << pre << "tracking.png'\n"
     << "set datafile separator ','\nset style data lines\nunset xtics\nset xtics\n"
     << "set xlabel 't (s)'\nset yrange [*:*]\nset key outside right\n"
     << "set multiplot layout 2,2 title '" << scenario << ": tracking at "
     << TrialTitle(s.trials.back()) << "'\n";
  // Thirteen distinguishable colours, one per controller in every panel.
  static const char* const kColors[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                        "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                                        "#bcbd22", "#17becf", "#000000", "#aec7e8",
                                        "#98df8a"};
  const char* panels[4][3] = {{"q1 (rad)", "2", "4"}, {"q2 (rad)", "3", "5"},
                              {"tau1 (N m)", "8", ""}, {"tau2 (N m)", "9", ""}};
  for (const auto& p : panels) {
    gp << "set title '" << p[0] << "'\nset ylabel '" << p[0] << "'\nplot ";
    if (p[2][0] != '\0') {
      gp << "'" << pre << "trajectory_" << controllers.front() << "_" << m
         << ".csv' every ::1 using 1:"
         << p[2] << " title 'reference' lw 2 dt 2 lc rgb 'black', ";
    }
    for (size_t c = 0; c < controllers.size(); ++c) {
      gp << (c ? ", " : "") << "'" << pre << "trajectory_" << controllers[c] << "_" << m
         << ".csv' every ::1 using 1:" << p[1] << " title '" << controllers[c] << "' lc rgb '"
         << kColors[c % (sizeof kColors / sizeof kColors[0])] << "'";
    }
    gp << "\n";
  }
  gp << "unset multiplot\n";
  return static_cast<bool>(gp);
}

// The scenario files, with the flags that override them applied.
std::vector<nmpc::ArmScenario> LoadScenarios(const CLI::App& app,
                                             const nmpc::apps::CompareFlags& flags) {
  using nmpc::apps::Given;
  std::vector<nmpc::ArmScenario> scenarios;
  for (const std::string& name : flags.scenarios) {
    nmpc::ArmScenario s = nmpc::apps::ResolveScenario(name, flags.scenario_dir);
    for (const nmpc::ArmScenario& other : scenarios) {
      if (other.name == s.name) {
        throw nmpc::ScenarioError(name + ": a second scenario named '" + s.name + "'");
      }
    }
    if (Given(app, "--mismatch")) {
      s.trials.clear();
      for (double delta : flags.mismatches) {
        s.trials.push_back(nmpc::UniformTrial(s.plant, delta));
        for (size_t i = 0; i + 1 < s.trials.size(); ++i) {
          if (s.trials[i].label == s.trials.back().label) {
            throw std::invalid_argument("--mismatch " + s.trials[i].label + " given twice");
          }
        }
      }
    }
    std::string why;
    if (Given(app, "--duration") && !nmpc::SetDuration(flags.duration, &s, &why)) {
      throw std::invalid_argument("--duration " + std::to_string(flags.duration) +
                                  " with scenario " + s.name + "'s dt: " + why);
    }
    if (Given(app, "--gp-seed")) s.excitation.seed = flags.gp_seed;
    if (Given(app, "--sparse-points")) s.sparse_points = flags.sparse_points;
    if (Given(app, "--ard") || Given(app, "--isotropic")) s.gp.ard = flags.ard;
    if (s.sparse_points > s.excitation.steps) {
      throw std::invalid_argument("--sparse-points " + std::to_string(s.sparse_points) +
                                  " is more than scenario " + s.name + "'s " +
                                  std::to_string(s.excitation.steps) + " GP points");
    }
    scenarios.push_back(std::move(s));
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
  const std::vector<nmpc::ArmScenario> scenarios = LoadScenarios(app, flags);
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
  const bool need_gps = nmpc::apps::AnyNeedsGps(controllers);
  const bool need_sparse = nmpc::apps::AnySparse(controllers);
  if (need_gps && !MakeDirectory(gp_dir, &why)) {
    std::fprintf(stderr, "nmpc_compare: %s\n", why.c_str());
    return 2;
  }

  std::vector<RunRow> rows;
  bool diverged = false;
  size_t total = 0;
  for (const nmpc::ArmScenario& s : scenarios) total += controllers.size() * s.trials.size();
  // The four GPs (and their subsets) of each trial, by key: shared by the
  // scenarios whose plant, trial and GP settings agree.
  std::map<std::string, std::pair<nmpc::ArmGpModels, nmpc::ArmGpModels>> models;
  for (const nmpc::ArmScenario& s : scenarios) {
    nmpc::ClosedLoop<TwoLinkArm> loop(TwoLinkArm(s.plant), s.reference, s.loop);
    for (const nmpc::MismatchTrial& trial : s.trials) {
      const TwoLinkArm nominal(trial.nominal);
      const std::string label = std::isnan(trial.delta) ? trial.label : "delta" + trial.label;
      const std::string key = nmpc::apps::GpKey(s, trial.nominal, label);
      if (need_gps && models.count(key) == 0) {
        auto& m = models[key];
        if (!retrain && nmpc::ArmGpFilesExist(gp_dir, key)) {
          m.first = nmpc::LoadArmGps(gp_dir, key);
          std::fprintf(stderr, "loaded the 4 GPs for mismatch %s from %s/%s_*.gp\n",
                       trial.label.c_str(), gp_dir.c_str(), key.c_str());
        } else {
          m.first = nmpc::apps::TrainGps(s, trial.nominal);
          nmpc::SaveArmGps(m.first, gp_dir, key);
          std::fprintf(stderr,
                       "trained the 4 GPs (%d points each) for mismatch %s in %.2f s, "
                       "saved as %s/%s_*.gp\n",
                       s.excitation.steps, trial.label.c_str(), m.first.training_seconds,
                       gp_dir.c_str(), key.c_str());
        }
        if (need_sparse) m.second = m.first.Sparse(s.sparse_points);
      }
      const auto gps = models.find(key);
      for (const std::string& name : controllers) {
        std::fprintf(stderr, "[%zu/%zu] %s: %s at mismatch %s ...", rows.size() + 1, total,
                     s.name.c_str(), name.c_str(), trial.label.c_str());
        const nmpc::ArmGpModels* g = nullptr;
        if (gps != models.end()) g = nmpc::IsSparse(name) ? &gps->second.second : &gps->second.first;
        auto controller = nmpc::apps::MakeController(name, nominal, g, s);
        RunRow row{s.name, name, trial.label, loop.Run(controller.get())};
        std::fprintf(stderr, " rmse (%.4g, %.4g) rad, median %.4f ms%s\n", row.result.rmse[0],
                     row.result.rmse[1], row.result.control_ms.median,
                     row.result.plant_diverged ? ", PLANT DIVERGED" : "");
        diverged = diverged || row.result.plant_diverged;
        const std::string traj = out + "/" + Prefix(s.name) + "trajectory_" + name + "_" +
                                 trial.label + ".csv";
        if (!WriteTrajectory(traj, row.result)) {
          std::fprintf(stderr, "nmpc_compare: cannot write '%s'\n", traj.c_str());
          return 2;
        }
        rows.push_back(std::move(row));
      }
    }
  }
  if (!WriteSummary(out + "/summary.csv", rows)) {
    std::fprintf(stderr, "nmpc_compare: cannot write '%s/summary.csv'\n", out.c_str());
    return 2;
  }

  std::printf("\n");
  for (const nmpc::ArmScenario& s : scenarios) {
    std::printf("%s: %d steps of %g s per run (%s)\n", s.name.c_str(), s.loop.steps, s.loop.dt,
                s.torque_limit.size() ? "torque limits" : "no torque limits");
  }
  std::printf(
      "control time per step in ms (feedback: median of the phase after the state is\n"
      "measured; the whole step but for the real-time iterations)\n");
  std::printf(
      "iterations a step: lin = linearisations (Gauss-Newton / SQP), qp = QP-solver\n"
      "iterations (box QP, interior point), ipopt = Ipopt's iterations\n");
  std::printf("%-15s %-15s %9s %11s %11s %9s %9s %9s %9s %9s %5s %6s %5s %5s %9s %9s\n",
              "scenario", "controller", "mismatch", "rmse_q1", "rmse_q2", "mean", "median", "p99",
              "max", "feedback", "lin", "qp", "ipopt", "fail", "max|tau1|", "max|tau2|");
  for (const RunRow& row : rows) {
    const auto& r = row.result;
    std::printf(
        "%-15s %-15s %9s %11.6f %11.6f %9.4f %9.4f %9.4f %9.4f %9.4f %5.2f %6.2f %5.2f %5d %9.3f "
        "%9.3f\n",
        row.scenario.c_str(), row.controller.c_str(), row.trial.c_str(), r.rmse[0], r.rmse[1],
        r.control_ms.mean, r.control_ms.median, r.control_ms.p99, r.control_ms.max,
        r.feedback_ms.median, r.linearizations_mean, r.qp_iterations_mean,
        r.ipopt_iterations_mean, r.failures, r.max_abs_tau[0], r.max_abs_tau[1]);
  }
  std::printf("\nwrote %s/summary.csv and %zu trajectories\n", out.c_str(), rows.size());

  if (!no_plots) {
    std::ofstream gp(out + "/plots.gp");
    gp << "# Drawn by nmpc_compare; run 'gnuplot plots.gp' in this folder to redraw.\n";
    bool ok = static_cast<bool>(gp);
    for (const nmpc::ArmScenario& s : scenarios) {
      ok = ok && WritePlotScript(out, s, controllers, rows, gp);
    }
    gp.close();
    if (!ok) {
      std::fprintf(stderr, "nmpc_compare: cannot write the plot script in '%s'\n", out.c_str());
      return 2;
    }
    if (nmpc::apps::RunGnuplot(out, "plots.gp")) {
      for (const nmpc::ArmScenario& s : scenarios) {
        std::printf("wrote %s/%srmse.png and %s/%stracking.png\n", out.c_str(),
                    Prefix(s.name).c_str(), out.c_str(), Prefix(s.name).c_str());
      }
    }
  }
  return diverged ? 1 : 0;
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
