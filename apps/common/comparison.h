// nmpc_compare's run of scenarios for any manipulator: each controller at
// each trial of each scenario, the GPs of each trial loaded or trained, the
// table, summary.csv, the trajectories and the plots. apps/compare.cc builds
// the two-link arm's experiments from its scenario files, apps/chain_compare.cc
// a URDF robot's.
//
// Per joint i = 1..n, the files have the columns
//   summary.csv:    scenario, controller, mismatch, rmse_q1..rmse_qn, mean_ms,
//                   median_ms, p99_ms, max_ms, max_abs_tau1..max_abs_tau_n,
//                   linearizations_mean, qp_iterations_mean,
//                   ipopt_iterations_mean, failures, feedback_median_ms
//   trajectory_*:   t, q1..qn, q1_ref..qn_ref, dq1..dqn, tau1..taun,
//                   control_ms, status, linearizations, qp_iterations,
//                   ipopt_iterations, evaluations
// (for the two-link arm exactly the columns these files always had).
#ifndef NMPC_APPS_COMMON_COMPARISON_H_
#define NMPC_APPS_COMMON_COMPARISON_H_

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "common/experiment.h"
#include "nmpc/sim/closed_loop.h"
#ifdef NMPC_HAVE_IPOPT
#include "nmpc/ipopt/ipopt_nmpc.h"
#include "nmpc/ipopt/ocp_ipopt_nmpc.h"
#endif

namespace nmpc::apps {

// The controller `name` (ControllerNames()) for any manipulator: the
// library's by MakePaperController, ipopt_nmpc and gp_ipopt_nmpc here.
template <class Model>
std::unique_ptr<Controller<Model>> MakeComparedController(const std::string& name,
                                                          const Model& nominal,
                                                          const ArmGpModels* gps,
                                                          const ArmControllerOptions& options,
                                                          const IpoptNmpcOptions& ipopt) {
#ifdef NMPC_HAVE_IPOPT
  if (name == "ipopt_nmpc" || name == "gp_ipopt_nmpc") {
    IpoptNmpcOptions o = ipopt;
    // With the GP forward correction both classes add Ipopt's
    // acceptable_iter 1 and watchdog_shortened_iter_trigger 1 themselves,
    // unless the scenario names them (IpoptOptionsForPrediction).
    std::shared_ptr<const VelocityCorrection<Model>> forward;
    if (name == "gp_ipopt_nmpc") {
      if (gps == nullptr) throw std::invalid_argument("controller '" + name + "' needs GP models");
      forward = gps->template ForwardCorrection<Model>();
    }
    // OcpIpoptNmpc for the arm only (a chain's would compile SecondOrderJets
    // of 4 nq inputs, 28 for the Panda; there kAuto is IpoptNmpc, and
    // IpoptNmpc refuses the other two); kCondensed is IpoptNmpc.
    if constexpr (std::is_same_v<Model, TwoLinkArm>) {
      if (o.transcription != IpoptNmpcOptions::Transcription::kCondensed) {
        auto c = std::make_unique<OcpIpoptNmpc<Model>>(nominal, o, forward);
        c->set_name(name);
        return c;
      }
    }
    auto c = std::make_unique<IpoptNmpc<Model>>(nominal, o, forward);
    c->set_name(name);
    return c;
  }
#else
  (void)ipopt;
#endif
  return MakePaperController(name, nominal, gps, options);
}

template <class Model>
struct Experiment {
  struct Trial {
    std::string label;   // names its rows and files
    std::string title;   // in the plots: "20% nominal model mismatch"
    Model nominal;       // the controllers' model
    std::string gp_key;  // the saved GPs' names: <key>_fd_q1.gp ...
  };
  std::string name;
  Model plant;
  SumOfSinesReference<Model> reference;
  ClosedLoopOptions<Model> loop;
  bool torque_limited = false;
  std::vector<Trial> trials;
  int gp_points = 0;  // the GPs' training points
  int sparse_points = 0;
  // Collects the excitation data of a trial and trains its GPs.
  std::function<ArmGpModels(const Trial&)> train;
  std::function<std::unique_ptr<Controller<Model>>(const std::string&, const Model&,
                                                   const ArmGpModels*)>
      make;
};

struct ComparisonOptions {
  std::vector<std::string> controllers;
  std::string out;     // exists
  std::string gp_dir;  // exists when a controller needs GPs
  bool plots = true;
  bool retrain = false;
};

namespace internal {

template <class Model>
struct RunRow {
  std::string scenario, controller, trial;
  ClosedLoopResult<Model> result;
};

// "<first>1,<first>2,..." for the n joints.
inline std::string JointColumns(const char* first, const char* last, int n) {
  std::string s;
  for (int i = 1; i <= n; ++i) s += (i > 1 ? "," : "") + std::string(first) + std::to_string(i) + last;
  return s;
}

template <class Model>
bool WriteTrajectory(const std::string& path, const ClosedLoopResult<Model>& r) {
  constexpr int n = Model::kNq;
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "t,%s,%s,%s,%s,control_ms,status,linearizations,qp_iterations,"
               "ipopt_iterations,evaluations\n", JointColumns("q", "", n).c_str(),
               JointColumns("q", "_ref", n).c_str(), JointColumns("dq", "", n).c_str(),
               JointColumns("tau", "", n).c_str());
  for (const auto& s : r.steps) {
    std::fprintf(f, "%.2f", s.t);
    for (int i = 0; i < n; ++i) std::fprintf(f, ",%.12g", s.x[i]);
    for (int i = 0; i < n; ++i) std::fprintf(f, ",%.12g", s.ref.q[i]);
    for (int i = 0; i < n; ++i) std::fprintf(f, ",%.12g", s.x[n + i]);
    for (int i = 0; i < n; ++i) std::fprintf(f, ",%.12g", s.tau[i]);
    std::fprintf(f, ",%.6f,%s,%d,%d,%d,%d\n", s.control_ms, StatusName(s.summary.status),
                 s.summary.linearizations, s.summary.qp_iterations, s.summary.ipopt_iterations,
                 s.summary.evaluations);
  }
  return std::fclose(f) == 0;
}

template <class Model>
bool WriteSummary(const std::string& path, const std::vector<RunRow<Model>>& rows) {
  constexpr int n = Model::kNq;
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f,
               "scenario,controller,mismatch,%s,mean_ms,median_ms,p99_ms,max_ms,%s,"
               "linearizations_mean,qp_iterations_mean,ipopt_iterations_mean,failures,"
               "feedback_median_ms\n",
               JointColumns("rmse_q", "", n).c_str(), JointColumns("max_abs_tau", "", n).c_str());
  for (const RunRow<Model>& row : rows) {
    const auto& r = row.result;
    std::fprintf(f, "%s,%s,%s", row.scenario.c_str(), row.controller.c_str(), row.trial.c_str());
    for (int i = 0; i < n; ++i) std::fprintf(f, ",%.12g", r.rmse[i]);
    std::fprintf(f, ",%.6f,%.6f,%.6f,%.6f", r.control_ms.mean, r.control_ms.median,
                 r.control_ms.p99, r.control_ms.max);
    for (int i = 0; i < n; ++i) std::fprintf(f, ",%.9g", r.max_abs_tau[i]);
    std::fprintf(f, ",%.4f,%.4f,%.4f,%d,%.6f\n", r.linearizations_mean, r.qp_iterations_mean,
                 r.ipopt_iterations_mean, r.failures, r.feedback_ms.median);
  }
  return std::fclose(f) == 0;
}

// Files of a run: the paper scenario's keep the plain names.
inline std::string Prefix(const std::string& scenario) {
  return scenario == "paper" ? "" : scenario + "_";
}

// Gnuplot input: one block per trial of "controller rmse_q1 .. rmse_qn",
// and the script that draws <prefix>rmse.png (like the paper's Fig. 4) and
// <prefix>tracking.png (each joint's angle and torque) for one scenario.
template <class Model>
bool WritePlotScript(const std::string& out, const Experiment<Model>& s,
                     const std::vector<std::string>& controllers,
                     const std::vector<RunRow<Model>>& rows, std::ofstream& gp) {
  constexpr int n = Model::kNq;
  const std::string& scenario = s.name;
  const std::string pre = Prefix(scenario);
  const size_t trials = s.trials.size();
  {
    std::ofstream dat(out + "/" + pre + "rmse.dat");
    for (const auto& t : s.trials) {
      dat << "# mismatch " << t.label << "\n";
      for (const RunRow<Model>& r : rows) {
        if (r.trial == t.label && r.scenario == scenario) {
          dat << r.controller;
          for (int i = 0; i < n; ++i) dat << " " << r.result.rmse[i];
          dat << "\n";
        }
      }
      dat << "\n\n";
    }
    if (!dat) return false;
  }
  // Wider bars' groups for more joints.
  gp << "reset\nset terminal pngcairo size " << 420 * trials * (n <= 2 ? 1 : (n + 1) / 2)
     << ",420 font 'sans,10'\n"
     << "set termoption noenhanced\nset output '" << pre << "rmse.png'\n"
     << "set style data histograms\nset style histogram clustered gap 1\n"
     << "set style fill solid 0.8 border -1\nset boxwidth 0.9\nset grid ytics\n"
     << "set ylabel 'RMSE (rad)'\nset yrange [0:*]\nset xtics rotate by -30\n"
     << "set multiplot layout 1," << trials << "\n";
  for (size_t t = 0; t < trials; ++t) {
    gp << "set title '" << scenario << ": " << s.trials[t].title << "'\n"
       << "plot '" << pre << "rmse.dat' index " << t << " using 2:xtic(1) title 'q1'";
    for (int i = 1; i < n; ++i) {
      gp << ", '' index " << t << " using " << i + 2 << " title 'q" << i + 1 << "'";
    }
    gp << "\n";
  }
  gp << "unset multiplot\n";
  const std::string m = s.trials.back().label;
  // Two joints: angles above, torques below; more: one row per joint.
  const bool wide = n <= 2;
  gp << "set terminal pngcairo size 1200," << (wide ? 800 : 260 * n)
     << " font 'sans,10'\nset termoption noenhanced\n"
     << "set output '" << pre << "tracking.png'\n"
     << "set datafile separator ','\nset style data lines\nunset xtics\nset xtics\n"
     << "set xlabel 't (s)'\nset yrange [*:*]\nset key outside right\n"
     << "set multiplot layout " << (wide ? 2 : n) << "," << (wide ? n : 2)
     << (wide ? "" : " columnsfirst") << " title '" << scenario << ": tracking at "
     << s.trials.back().title << "'\n";
  // Thirteen distinguishable colours, one per controller in every panel.
  static const char* const kColors[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                        "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                                        "#bcbd22", "#17becf", "#000000", "#aec7e8",
                                        "#98df8a"};
  // Columns (1-based): t, q_i at 2 + i, q_i_ref at 2 + n + i, tau_i at 2 + 3n + i.
  for (int panel = 0; panel < 2 * n; ++panel) {
    const bool angle = panel < n;
    const int i = angle ? panel : panel - n;
    const std::string title = angle ? "q" + std::to_string(i + 1) + " (rad)"
                                    : "tau" + std::to_string(i + 1) + " (N m)";
    const int column = angle ? 2 + i : 2 + 3 * n + i;
    // More joints: the controllers' key on the first row only.
    if (!wide) gp << (i == 0 ? "set key outside right\n" : "unset key\n");
    gp << "set title '" << title << "'\nset ylabel '" << title << "'\nplot ";
    if (angle) {
      gp << "'" << pre << "trajectory_" << controllers.front() << "_" << m
         << ".csv' every ::1 using 1:" << 2 + n + i
         << " title 'reference' lw 2 dt 2 lc rgb 'black', ";
    }
    for (size_t c = 0; c < controllers.size(); ++c) {
      gp << (c ? ", " : "") << "'" << pre << "trajectory_" << controllers[c] << "_" << m
         << ".csv' every ::1 using 1:" << column << " title '" << controllers[c] << "' lc rgb '"
         << kColors[c % (sizeof kColors / sizeof kColors[0])] << "'";
    }
    gp << "\n";
  }
  gp << "unset multiplot\n";
  return static_cast<bool>(gp);
}

}  // namespace internal

// Runs and reports; the exit status of nmpc_compare (0 done, 1 a run
// diverged, 2 a file could not be written).
template <class Model>
int RunComparison(const std::vector<Experiment<Model>>& experiments,
                  const ComparisonOptions& o) {
  constexpr int n = Model::kNq;
  using Row = internal::RunRow<Model>;
  const std::vector<std::string>& controllers = o.controllers;
  const std::string& out = o.out;
  const bool need_gps = AnyNeedsGps(controllers);
  const bool need_sparse = AnySparse(controllers);
  std::vector<Row> rows;
  bool diverged = false;
  size_t total = 0;
  for (const auto& s : experiments) total += controllers.size() * s.trials.size();
  // The GPs (and their subsets) of each trial, by key: shared by the
  // scenarios whose plant, trial and GP settings agree.
  std::map<std::string, std::pair<ArmGpModels, ArmGpModels>> models;
  for (const Experiment<Model>& s : experiments) {
    ClosedLoop<Model> loop(s.plant, s.reference, s.loop);
    for (const auto& trial : s.trials) {
      const std::string& key = trial.gp_key;
      if (need_gps && models.count(key) == 0) {
        auto& m = models[key];
        if (!o.retrain && ArmGpFilesExist(o.gp_dir, key, n)) {
          m.first = LoadArmGps(o.gp_dir, key, n);
          std::fprintf(stderr, "loaded the %d GPs for mismatch %s from %s/%s_*.gp\n", 2 * n,
                       trial.label.c_str(), o.gp_dir.c_str(), key.c_str());
        } else {
          m.first = s.train(trial);
          SaveArmGps(m.first, o.gp_dir, key);
          std::fprintf(stderr,
                       "trained the %d GPs (%d points each) for mismatch %s in %.2f s, "
                       "saved as %s/%s_*.gp\n",
                       2 * n, s.gp_points, trial.label.c_str(), m.first.training_seconds,
                       o.gp_dir.c_str(), key.c_str());
        }
        if (need_sparse) m.second = m.first.Sparse(s.sparse_points);
      }
      const auto gps = models.find(key);
      for (const std::string& name : controllers) {
        std::fprintf(stderr, "[%zu/%zu] %s: %s at mismatch %s ...", rows.size() + 1, total,
                     s.name.c_str(), name.c_str(), trial.label.c_str());
        const ArmGpModels* g = nullptr;
        if (gps != models.end()) g = IsSparse(name) ? &gps->second.second : &gps->second.first;
        auto controller = s.make(name, trial.nominal, g);
        Row row{s.name, name, trial.label, loop.Run(controller.get())};
        std::fprintf(stderr, " rmse (");
        for (int i = 0; i < n; ++i) std::fprintf(stderr, "%s%.4g", i ? ", " : "", row.result.rmse[i]);
        std::fprintf(stderr, ") rad, median %.4f ms%s\n", row.result.control_ms.median,
                     row.result.plant_diverged ? ", PLANT DIVERGED" : "");
        diverged = diverged || row.result.plant_diverged;
        const std::string traj = out + "/" + internal::Prefix(s.name) + "trajectory_" + name +
                                 "_" + trial.label + ".csv";
        if (!internal::WriteTrajectory(traj, row.result)) {
          std::fprintf(stderr, "nmpc_compare: cannot write '%s'\n", traj.c_str());
          return 2;
        }
        rows.push_back(std::move(row));
      }
    }
  }
  if (!internal::WriteSummary(out + "/summary.csv", rows)) {
    std::fprintf(stderr, "nmpc_compare: cannot write '%s/summary.csv'\n", out.c_str());
    return 2;
  }

  std::printf("\n");
  for (const auto& s : experiments) {
    std::printf("%s: %d steps of %g s per run (%s)\n", s.name.c_str(), s.loop.steps, s.loop.dt,
                s.torque_limited ? "torque limits" : "no torque limits");
  }
  std::printf(
      "control time per step in ms (feedback: median of the phase after the state is\n"
      "measured; the whole step but for the real-time iterations)\n");
  std::printf(
      "iterations a step: lin = linearisations (Gauss-Newton / SQP), qp = QP-solver\n"
      "iterations (box QP, interior point), ipopt = Ipopt's iterations\n");
  std::printf("%-15s %-15s %9s", "scenario", "controller", "mismatch");
  for (int i = 1; i <= n; ++i) std::printf(" %11s", ("rmse_q" + std::to_string(i)).c_str());
  std::printf(" %9s %9s %9s %9s %9s %5s %6s %5s %5s", "mean", "median", "p99", "max", "feedback",
              "lin", "qp", "ipopt", "fail");
  for (int i = 1; i <= n; ++i) std::printf(" %9s", ("max|tau" + std::to_string(i) + "|").c_str());
  std::printf("\n");
  for (const Row& row : rows) {
    const auto& r = row.result;
    std::printf("%-15s %-15s %9s", row.scenario.c_str(), row.controller.c_str(),
                row.trial.c_str());
    for (int i = 0; i < n; ++i) std::printf(" %11.6f", r.rmse[i]);
    std::printf(" %9.4f %9.4f %9.4f %9.4f %9.4f %5.2f %6.2f %5.2f %5d", r.control_ms.mean,
                r.control_ms.median, r.control_ms.p99, r.control_ms.max, r.feedback_ms.median,
                r.linearizations_mean, r.qp_iterations_mean, r.ipopt_iterations_mean, r.failures);
    for (int i = 0; i < n; ++i) std::printf(" %9.3f", r.max_abs_tau[i]);
    std::printf("\n");
  }
  std::printf("\nwrote %s/summary.csv and %zu trajectories\n", out.c_str(), rows.size());

  if (o.plots) {
    std::ofstream gp(out + "/plots.gp");
    gp << "# Drawn by nmpc_compare; run 'gnuplot plots.gp' in this folder to redraw.\n";
    bool ok = static_cast<bool>(gp);
    for (const auto& s : experiments) {
      ok = ok && internal::WritePlotScript(out, s, controllers, rows, gp);
    }
    gp.close();
    if (!ok) {
      std::fprintf(stderr, "nmpc_compare: cannot write the plot script in '%s'\n", out.c_str());
      return 2;
    }
    if (RunGnuplot(out, "plots.gp")) {
      for (const auto& s : experiments) {
        const std::string pre = internal::Prefix(s.name);
        std::printf("wrote %s/%srmse.png and %s/%stracking.png\n", out.c_str(), pre.c_str(),
                    out.c_str(), pre.c_str());
      }
    }
  }
  return diverged ? 1 : 0;
}

}  // namespace nmpc::apps

#endif  // NMPC_APPS_COMMON_COMPARISON_H_
