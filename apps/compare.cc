// nmpc_compare: the solver comparison on the paper scenario and the
// torque-limited one (SCENARIO.md).
//
//   nmpc_compare [--controllers pd_id,mpc,nmpc,gp_id,...] [--mismatch 0.1,0.2,0.3]
//                [--out results] [--scenario paper,torque_limited] [--duration 10]
//                [--no-plots]
//                [--gp-dir DIR] [--gp-seed 1] [--sparse-points 150] [--retrain]
//
// The gp_* controllers need the four GPs of each mismatch: they are loaded
// from --gp-dir (default <out>/gp_models) when saved there under the key
// paper_delta<delta>_seed<seed>, else collected, trained and saved there.
//
// Runs each controller at each model mismatch, prints a table like the
// paper's Table II / Fig. 4, and writes to --out:
//   summary.csv                        one row per run (columns below)
//   trajectory_<controller>_<delta>.csv per run: t, q, q_ref, dq, tau, ms, status
//   (torque_limited_trajectory_... for the torque-limited scenario)
//   rmse.png, tracking.png             gnuplot plots (when gnuplot is installed)
// Exit status: 0 done, 1 a run diverged, 2 bad command line or output folder.
#include <algorithm>
#include <exception>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <vector>

#include "common/cli.h"
#include "common/compare_flags.h"
#include "nmpc/sim/paper_scenario.h"
#ifdef NMPC_HAVE_IPOPT
#include "nmpc/ipopt/ipopt_nmpc.h"
#endif

namespace {

using nmpc::TwoLinkArm;

// The library's controllers, and with Ipopt also ipopt_nmpc and gp_ipopt_nmpc.
std::vector<std::string> ControllerNames() {
  std::vector<std::string> names = nmpc::ArmControllerNames();
#ifdef NMPC_HAVE_IPOPT
  names.push_back("ipopt_nmpc");
  names.push_back("gp_ipopt_nmpc");
#endif
  return names;
}

std::unique_ptr<nmpc::Controller<TwoLinkArm>> MakeController(const std::string& name,
                                                             const TwoLinkArm& nominal,
                                                             const nmpc::ArmGpModels* gps,
                                                             const Eigen::VectorXd& limit) {
#ifdef NMPC_HAVE_IPOPT
  if (name == "ipopt_nmpc" || name == "gp_ipopt_nmpc") {
    nmpc::IpoptNmpcOptions o;
    o.torque_limit = limit;
    // The GP mean's rounding noise (about 1e-11 relative) keeps Ipopt from
    // its tol of 1e-8 for many iterations: stop at the first iterate within
    // Ipopt's acceptable_tol (1e-6) instead. Measured: 35 ms -> 4 ms a step,
    // the closed loop unchanged to 6 digits (and equal to gp_nmpc's).
    if (name == "gp_ipopt_nmpc") o.ipopt.integer_options["acceptable_iter"] = 1;
    return std::make_unique<nmpc::IpoptNmpc<TwoLinkArm>>(
        nominal, o, name == "ipopt_nmpc" ? nullptr : gps->ForwardCorrection());
  }
#endif
  return nmpc::MakeArmController(name, nominal, gps, limit);
}

struct RunRow {
  std::string scenario;
  std::string controller;
  double mismatch = 0.0;
  nmpc::ClosedLoopResult<TwoLinkArm> result;
};

std::string FormatDelta(double d) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", d);
  return buf;
}

bool MakeDirectory(const std::string& path, std::string* why) {
  std::string partial;
  std::stringstream parts(path);
  std::string piece;
  if (!path.empty() && path[0] == '/') partial = "/";
  while (std::getline(parts, piece, '/')) {
    if (piece.empty()) continue;
    partial += piece + "/";
    if (mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST) {
      *why = "cannot create output folder '" + partial + "': " + std::strerror(errno);
      return false;
    }
  }
  struct stat st;
  if (stat(path.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    *why = "output path '" + path + "' is not a folder";
    return false;
  }
  return true;
}

bool WriteTrajectory(const std::string& path, const nmpc::ClosedLoopResult<TwoLinkArm>& r) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "t,q1,q2,q1_ref,q2_ref,dq1,dq2,tau1,tau2,control_ms,status,iterations,evaluations\n");
  for (const auto& s : r.steps) {
    std::fprintf(f, "%.2f,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.6f,%s,%d,%d\n", s.t,
                 s.x[0], s.x[1], s.ref.q[0], s.ref.q[1], s.x[2], s.x[3], s.tau[0], s.tau[1],
                 s.control_ms, nmpc::StatusName(s.summary.status), s.summary.iterations,
                 s.summary.evaluations);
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
               "max_abs_tau1,max_abs_tau2,iterations_mean,failures,feedback_median_ms\n");
  for (const RunRow& row : rows) {
    const auto& r = row.result;
    std::fprintf(f, "%s,%s,%s,%.12g,%.12g,%.6f,%.6f,%.6f,%.6f,%.9g,%.9g,%.4f,%d,%.6f\n",
                 row.scenario.c_str(), row.controller.c_str(), FormatDelta(row.mismatch).c_str(),
                 r.rmse[0], r.rmse[1], r.control_ms.mean, r.control_ms.median, r.control_ms.p99,
                 r.control_ms.max, r.max_abs_tau[0], r.max_abs_tau[1], r.iterations_mean,
                 r.failures, r.feedback_ms.median);
  }
  return std::fclose(f) == 0;
}

// Gnuplot input: one block per mismatch of "controller rmse_q1 rmse_q2", and
// the script that draws <prefix>rmse.png (like the paper's Fig. 4) and
// <prefix>tracking.png for one scenario.
bool WritePlotScript(const std::string& out, const std::string& scenario,
                     const std::vector<std::string>& controllers,
                     const std::vector<double>& mismatches, const std::vector<RunRow>& rows,
                     std::ofstream& gp) {
  const std::string pre = Prefix(scenario);
  {
    std::ofstream dat(out + "/" + pre + "rmse.dat");
    for (double m : mismatches) {
      dat << "# mismatch " << FormatDelta(m) << "\n";
      for (const RunRow& r : rows) {
        if (r.mismatch == m && r.scenario == scenario) {
          dat << r.controller << " " << r.result.rmse[0] << " " << r.result.rmse[1] << "\n";
        }
      }
      dat << "\n\n";
    }
    if (!dat) return false;
  }
  gp << "reset\nset terminal pngcairo size " << 420 * mismatches.size() << ",420 font 'sans,10'\n"
     << "set termoption noenhanced\nset output '" << pre << "rmse.png'\n"
     << "set style data histograms\nset style histogram clustered gap 1\n"
     << "set style fill solid 0.8 border -1\nset boxwidth 0.9\nset grid ytics\n"
     << "set ylabel 'RMSE (rad)'\nset yrange [0:*]\nset xtics rotate by -30\n"
     << "set multiplot layout 1," << mismatches.size() << "\n";
  for (size_t i = 0; i < mismatches.size(); ++i) {
    gp << "set title '" << scenario << ": " << static_cast<int>(mismatches[i] * 100 + 0.5)
       << "% nominal model mismatch'\n"
       << "plot '" << pre << "rmse.dat' index " << i << " using 2:xtic(1) title 'q1', '' index " << i
       << " using 3 title 'q2'\n";
  }
  gp << "unset multiplot\n";
  const std::string m = FormatDelta(mismatches.back());
  gp << "set terminal pngcairo size 1200,800 font 'sans,10'\nset termoption noenhanced\n"
     << "set output '" << pre << "tracking.png'\n"
     << "set datafile separator ','\nset style data lines\nunset xtics\nset xtics\n"
     << "set xlabel 't (s)'\nset yrange [*:*]\nset key outside right\n"
     << "set multiplot layout 2,2 title '" << scenario << ": tracking at "
     << static_cast<int>(mismatches.back() * 100 + 0.5) << "% mismatch'\n";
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

}  // namespace

int Run(int argc, char** argv) {
  CLI::App app{"Runs the paper's controllers on the paper scenario and compares them.",
               "nmpc_compare"};
  nmpc::apps::CompareFlags flags;
  flags.controllers = ControllerNames();  // all of them
  nmpc::apps::AddCompareFlags(app, ControllerNames(), &flags);
  if (const auto status = nmpc::apps::Parse(app, argc, argv)) return *status;
  const std::vector<std::string>& controllers = flags.controllers;
  const std::vector<double>& mismatches = flags.mismatches;
  const std::string& out = flags.out;
  const std::vector<std::string>& scenarios = flags.scenarios;
  const double duration = flags.duration;
  const bool no_plots = flags.no_plots, retrain = flags.retrain;
  std::string gp_dir = flags.gp_dir;
  const unsigned gp_seed = flags.gp_seed;
  const int sparse_points = flags.sparse_points;
  nmpc::GpOptions gp_options = nmpc::PaperGpOptions();
  gp_options.ard = flags.ard;
  std::string why;
  if (out.empty() || !MakeDirectory(out, &why)) {
    std::fprintf(stderr, "nmpc_compare: %s\n", out.empty() ? "--out is empty" : why.c_str());
    return 2;
  }

  if (gp_dir.empty()) gp_dir = out + "/gp_models";
  bool need_gps = false, need_sparse = false;
  for (const std::string& c : controllers) {
    need_gps = need_gps || nmpc::NeedsGps(c);
    need_sparse = need_sparse || nmpc::IsSparse(c);
  }
  if (need_gps && !MakeDirectory(gp_dir, &why)) {
    std::fprintf(stderr, "nmpc_compare: %s\n", why.c_str());
    return 2;
  }

  const int steps = std::max(1, static_cast<int>(std::lround(duration / 0.01)));
  std::vector<RunRow> rows;
  bool diverged = false;
  const size_t total = scenarios.size() * controllers.size() * mismatches.size();
  // The four GPs (and their subsets) of each mismatch, shared by the scenarios.
  std::vector<nmpc::ArmGpModels> gps(mismatches.size()), sparse(mismatches.size());
  for (size_t i = 0; i < mismatches.size() && need_gps; ++i) {
    const double m = mismatches[i];
    const TwoLinkArm nominal(nmpc::TwoLinkArmParameters().Scaled(m));
    const std::string key = "paper_delta" + FormatDelta(m) + "_seed" + std::to_string(gp_seed);
    try {
      if (!retrain && nmpc::ArmGpFilesExist(gp_dir, key)) {
        gps[i] = nmpc::LoadArmGps(gp_dir, key);
        std::fprintf(stderr, "loaded the 4 GPs for %g%% mismatch from %s/%s_*.gp\n", m * 100,
                     gp_dir.c_str(), key.c_str());
      } else {
        nmpc::ExcitationOptions ex;
        ex.seed = gp_seed;
        gps[i] = nmpc::TrainArmGps(nmpc::CollectArmTrainingData(TwoLinkArm(), nominal, ex),
                                   gp_options);
        nmpc::SaveArmGps(gps[i], gp_dir, key);
        std::fprintf(stderr,
                     "trained the 4 GPs (1000 points each) for %g%% mismatch in %.2f s, "
                     "saved as %s/%s_*.gp\n",
                     m * 100, gps[i].training_seconds, gp_dir.c_str(), key.c_str());
      }
      if (need_sparse) sparse[i] = gps[i].Sparse(sparse_points);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "nmpc_compare: %s\n", e.what());
      return 2;
    }
  }
  for (const std::string& scenario : scenarios) {
    nmpc::ClosedLoopOptions<TwoLinkArm> loop_options = nmpc::ScenarioLoopOptions(scenario);
    loop_options.steps = steps;
    const Eigen::VectorXd limit = nmpc::ScenarioTorqueLimit(scenario);
    nmpc::ClosedLoop<TwoLinkArm> loop(TwoLinkArm(), nmpc::PaperReference(), loop_options);
    for (size_t i = 0; i < mismatches.size(); ++i) {
      const double m = mismatches[i];
      const TwoLinkArm nominal(nmpc::TwoLinkArmParameters().Scaled(m));
      for (const std::string& name : controllers) {
        std::fprintf(stderr, "[%zu/%zu] %s: %s at %g%% mismatch ...", rows.size() + 1, total,
                     scenario.c_str(), name.c_str(), m * 100);
        auto controller =
            MakeController(name, nominal, nmpc::IsSparse(name) ? &sparse[i] : &gps[i], limit);
        RunRow row{scenario, name, m, loop.Run(controller.get())};
        std::fprintf(stderr, " rmse (%.4g, %.4g) rad, median %.4f ms%s\n", row.result.rmse[0],
                     row.result.rmse[1], row.result.control_ms.median,
                     row.result.plant_diverged ? ", PLANT DIVERGED" : "");
        diverged = diverged || row.result.plant_diverged;
        const std::string traj = out + "/" + Prefix(scenario) + "trajectory_" + name + "_" +
                                 FormatDelta(m) + ".csv";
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

  std::printf(
      "\n%d steps of 0.01 s per run; control time per step in ms (feedback: median of the\n"
      "phase after the state is measured; the whole step but for the real-time iterations)\n",
      steps);
  std::printf("%-15s %-15s %8s %11s %11s %9s %9s %9s %9s %9s %7s %5s %9s %9s\n", "scenario",
              "controller", "mismatch", "rmse_q1", "rmse_q2", "mean", "median", "p99", "max",
              "feedback", "iters", "fail", "max|tau1|", "max|tau2|");
  for (const RunRow& row : rows) {
    const auto& r = row.result;
    std::printf(
        "%-15s %-15s %7.0f%% %11.6f %11.6f %9.4f %9.4f %9.4f %9.4f %9.4f %7.2f %5d %9.3f %9.3f\n",
        row.scenario.c_str(), row.controller.c_str(), row.mismatch * 100, r.rmse[0], r.rmse[1],
        r.control_ms.mean, r.control_ms.median, r.control_ms.p99, r.control_ms.max,
        r.feedback_ms.median, r.iterations_mean, r.failures, r.max_abs_tau[0], r.max_abs_tau[1]);
  }
  std::printf("\nwrote %s/summary.csv and %zu trajectories\n", out.c_str(), rows.size());

  if (!no_plots) {
    std::ofstream gp(out + "/plots.gp");
    gp << "# Drawn by nmpc_compare; run 'gnuplot plots.gp' in this folder to redraw.\n";
    bool ok = static_cast<bool>(gp);
    for (const std::string& scenario : scenarios) {
      ok = ok && WritePlotScript(out, scenario, controllers, mismatches, rows, gp);
    }
    gp.close();
    if (!ok) {
      std::fprintf(stderr, "nmpc_compare: cannot write the plot script in '%s'\n", out.c_str());
      return 2;
    }
    if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) {
      std::fprintf(stderr,
                   "nmpc_compare: gnuplot not found, plots skipped (install it with "
                   "'apt-get install gnuplot-nox', then run 'gnuplot plots.gp' in %s)\n",
                   out.c_str());
    } else {
      const std::string cmd = "cd '" + out + "' && gnuplot plots.gp";
      if (std::system(cmd.c_str()) != 0) {
        std::fprintf(stderr, "nmpc_compare: gnuplot failed on %s/plots.gp\n", out.c_str());
      } else {
        for (const std::string& scenario : scenarios) {
          std::printf("wrote %s/%srmse.png and %s/%stracking.png\n", out.c_str(),
                      Prefix(scenario).c_str(), out.c_str(), Prefix(scenario).c_str());
        }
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
