#include "sweep.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/global_control.h>
#include <oneapi/tbb/info.h>
#include <oneapi/tbb/parallel_for.h>

#include "common/experiment.h"
#include "nmpc/sim/metrics.h"

namespace nmpc::apps {
namespace {

// One closed-loop run of a sweep.
struct SweepRow {
  std::string scenario;
  unsigned long long seed = 0;
  long draw = 0;
  std::string controller;
  std::array<double, kArmParameters> factors{};  // nominal / plant, per parameter
  double rmse_q1 = 0, rmse_q2 = 0, mean_ms = 0, median_ms = 0, max_ms = 0;
  double max_abs_tau1 = 0, max_abs_tau2 = 0;
  double linearizations_mean = 0, qp_iterations_mean = 0, ipopt_iterations_mean = 0;
  int failures = 0, diverged = 0;
};

// The columns of sweep_runs.csv; mean_ms, median_ms and max_ms are the
// measured ones (they differ between runs), the others are reproducible.
std::string RunsHeader() {
  std::string h = "scenario,seed,draw,controller";
  for (const char* p : ArmParameterNames()) h += std::string(",factor_") + p;
  return h + ",rmse_q1,rmse_q2,mean_ms,median_ms,max_ms,max_abs_tau1,max_abs_tau2,"
             "linearizations_mean,qp_iterations_mean,ipopt_iterations_mean,failures,diverged";
}

bool WriteRuns(const std::string& path, const std::vector<SweepRow>& rows) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "%s\n", RunsHeader().c_str());
  for (const SweepRow& r : rows) {
    std::fprintf(f, "%s,%llu,%ld,%s", r.scenario.c_str(), r.seed, r.draw, r.controller.c_str());
    for (double x : r.factors) std::fprintf(f, ",%.17g", x);
    std::fprintf(f, ",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d,%d\n", r.rmse_q1,
                 r.rmse_q2, r.mean_ms, r.median_ms, r.max_ms, r.max_abs_tau1, r.max_abs_tau2,
                 r.linearizations_mean, r.qp_iterations_mean, r.ipopt_iterations_mean,
                 r.failures, r.diverged);
  }
  return std::fclose(f) == 0;
}

// Reads a sweep_runs.csv; throws std::runtime_error naming the file and line.
std::vector<SweepRow> ReadRuns(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string line;
  if (!std::getline(in, line) || line != RunsHeader()) {
    throw std::runtime_error(path + ":1: not a sweep_runs.csv header");
  }
  std::vector<SweepRow> rows;
  for (int n = 2; std::getline(in, line); ++n) {
    const std::string where = path + ":" + std::to_string(n) + ": ";
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    constexpr size_t kColumns = 4 + kArmParameters + 12;
    if (cells.size() != kColumns) {
      throw std::runtime_error(where + "expected " + std::to_string(kColumns) +
                               " columns, got " + std::to_string(cells.size()));
    }
    size_t i = 0;
    const auto number = [&](const char* what) {
      const std::string& c = cells[i++];
      char* end = nullptr;
      const double v = std::strtod(c.c_str(), &end);
      if (c.empty() || end != c.c_str() + c.size() || std::isnan(v)) {
        throw std::runtime_error(where + what + " '" + c + "' is not a number");
      }
      return v;
    };
    const auto whole = [&](const char* what) {
      const double v = number(what);
      if (v != std::floor(v) || v < 0 || v > 1e18) {
        throw std::runtime_error(where + what + " must be a whole number >= 0");
      }
      return v;
    };
    SweepRow r;
    r.scenario = cells[i++];
    r.seed = static_cast<unsigned long long>(whole("seed"));
    r.draw = static_cast<long>(whole("draw"));
    r.controller = cells[i++];
    if (r.scenario.empty() || r.controller.empty()) {
      throw std::runtime_error(where + "empty scenario or controller");
    }
    for (double& f : r.factors) f = number("factor");
    for (double* v : {&r.rmse_q1, &r.rmse_q2, &r.mean_ms, &r.median_ms, &r.max_ms,
                      &r.max_abs_tau1, &r.max_abs_tau2, &r.linearizations_mean,
                      &r.qp_iterations_mean, &r.ipopt_iterations_mean}) {
      *v = number("value");
    }
    r.failures = static_cast<int>(whole("failures"));
    r.diverged = static_cast<int>(whole("diverged"));
    rows.push_back(std::move(r));
  }
  return rows;
}

// Orders rows as one run writes them: scenarios and controllers in the
// order they first appear in `rows`, then by draw.
void SortRows(std::vector<SweepRow>* rows) {
  std::map<std::string, size_t> scenario_rank, controller_rank;
  for (const SweepRow& r : *rows) {
    scenario_rank.emplace(r.scenario, scenario_rank.size());
    controller_rank.emplace(r.controller, controller_rank.size());
  }
  std::stable_sort(rows->begin(), rows->end(), [&](const SweepRow& a, const SweepRow& b) {
    const size_t sa = scenario_rank[a.scenario], sb = scenario_rank[b.scenario];
    if (sa != sb) return sa < sb;
    if (a.draw != b.draw) return a.draw < b.draw;
    return controller_rank[a.controller] < controller_rank[b.controller];
  });
}

// The summary's metrics, in sweep_summary.csv's order.
constexpr int kMetrics = 4;
const char* const kMetricNames[kMetrics] = {"rmse_q1", "rmse_q2", "mean_ms", "median_ms"};

// One scenario and controller over its draws: the statistics of each metric.
struct Group {
  std::string scenario, controller;
  int diverged = 0;
  SampleStats stats[kMetrics];
};

// The groups in the order they first appear in `rows`.
std::vector<Group> Summarise(const std::vector<SweepRow>& rows) {
  std::vector<Group> groups;
  std::vector<std::array<std::vector<double>, kMetrics>> samples;
  for (const SweepRow& r : rows) {
    size_t g = 0;
    while (g < groups.size() &&
           !(groups[g].scenario == r.scenario && groups[g].controller == r.controller)) {
      ++g;
    }
    if (g == groups.size()) {
      groups.push_back({r.scenario, r.controller, 0, {}});
      samples.emplace_back();
    }
    groups[g].diverged += r.diverged;
    const double values[kMetrics] = {r.rmse_q1, r.rmse_q2, r.mean_ms, r.median_ms};
    for (int m = 0; m < kMetrics; ++m) samples[g][m].push_back(values[m]);
  }
  for (size_t g = 0; g < groups.size(); ++g) {
    for (int m = 0; m < kMetrics; ++m) groups[g].stats[m] = ComputeSampleStats(samples[g][m]);
  }
  return groups;
}

bool WriteSummary(const std::string& path, const std::vector<Group>& groups) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "scenario,controller,metric,runs,diverged,mean,std,p5,p50,p95\n");
  for (const Group& g : groups) {
    for (int m = 0; m < kMetrics; ++m) {
      const SampleStats& s = g.stats[m];
      std::fprintf(f, "%s,%s,%s,%d,%d,%.12g,%.12g,%.12g,%.12g,%.12g\n", g.scenario.c_str(),
                   g.controller.c_str(), kMetricNames[m], s.n, g.diverged, s.mean, s.std, s.p5,
                   s.p50, s.p95);
    }
  }
  return std::fclose(f) == 0;
}

void PrintSummary(const std::vector<Group>& groups) {
  std::printf("\n%-15s %-15s %5s %4s %23s %23s %20s\n", "scenario", "controller", "runs", "div",
              "rmse_q1 mean [p5, p95]", "rmse_q2 mean [p5, p95]", "ms mean (p50 of med)");
  for (const Group& g : groups) {
    const SampleStats &q1 = g.stats[0], &q2 = g.stats[1], &ms = g.stats[2], &med = g.stats[3];
    std::printf("%-15s %-15s %5d %4d %7.4f [%6.4f, %6.4f] %7.4f [%6.4f, %6.4f] %9.4f (%8.4f)\n",
                g.scenario.c_str(), g.controller.c_str(), q1.n, g.diverged, q1.mean, q1.p5,
                q1.p95, q2.mean, q2.p5, q2.p95, ms.mean, med.p50);
  }
}

// sweep_box.dat and sweep_box.gp, then gnuplot: one row of panels per
// scenario (RMSE q1, RMSE q2, mean control time on a log scale).
void Plot(const std::string& out, const std::vector<SweepRow>& rows) {
  std::vector<std::string> scenarios;
  for (const SweepRow& r : rows) {
    if (std::find(scenarios.begin(), scenarios.end(), r.scenario) == scenarios.end()) {
      scenarios.push_back(r.scenario);
    }
  }
  std::ofstream dat(out + "/sweep_box.dat");
  std::vector<size_t> controllers, draws;
  for (const std::string& s : scenarios) {
    dat << "# " << s << ": controller rmse_q1 rmse_q2 mean_ms\n";
    std::vector<std::string> names;
    size_t runs = 0;
    for (const SweepRow& r : rows) {
      if (r.scenario != s) continue;
      ++runs;
      if (std::find(names.begin(), names.end(), r.controller) == names.end()) {
        names.push_back(r.controller);
      }
      dat << r.controller << " " << r.rmse_q1 << " " << r.rmse_q2 << " " << r.mean_ms << "\n";
    }
    dat << "\n\n";
    controllers.push_back(names.size());
    draws.push_back(runs / std::max<size_t>(1, names.size()));
  }
  std::ofstream gp(out + "/sweep_box.gp");
  gp << "# Drawn by nmpc_compare; run 'gnuplot sweep_box.gp' in this folder to redraw.\n"
     << "set terminal pngcairo size 1500," << 380 * scenarios.size() << " font 'sans,9'\n"
     << "set termoption noenhanced\nset output 'sweep_box.png'\n"
     << "set style fill solid 0.5 border -1\nset style boxplot outliers pointtype 7\n"
     << "set pointsize 0.4\nset style data boxplot\nset boxwidth 0.6\nset xtics rotate by -35\n"
     << "set grid ytics\nset multiplot layout " << scenarios.size() << ",3\n";
  const char* panels[3][3] = {{"2", "RMSE q1 (rad)", "#1f77b4"},
                              {"3", "RMSE q2 (rad)", "#ff7f0e"},
                              {"4", "mean control time (ms)", "#2ca02c"}};
  for (size_t i = 0; i < scenarios.size(); ++i) {
    gp << "set xrange [0.5:" << controllers[i] + 0.5 << "]\n";
    for (int p = 0; p < 3; ++p) {
      gp << (p == 2 ? "set logscale y\n" : "unset logscale y\n") << "set title '"
         << scenarios[i] << ": " << panels[p][1] << ", " << draws[i] << " draws'\n"
         << "plot 'sweep_box.dat' index " << i << " using (1):" << panels[p][0]
         << ":(0.6):1 notitle lc rgb '" << panels[p][2] << "'\n";
    }
  }
  gp << "unset multiplot\n";
  gp.close();
  dat.close();
  if (RunGnuplot(out, "sweep_box.gp")) std::printf("wrote %s/sweep_box.png\n", out.c_str());
}

int WriteOutputs(const std::string& out, const std::vector<SweepRow>& rows, bool plots) {
  const std::vector<Group> groups = Summarise(rows);
  const std::string runs = out + "/sweep_runs.csv", summary = out + "/sweep_summary.csv";
  const auto cannot_write = [](const std::string& path) {
    std::fprintf(stderr, "nmpc_compare: cannot write '%s'\n", path.c_str());
    return 2;
  };
  if (!WriteRuns(runs, rows)) return cannot_write(runs);
  if (!WriteSummary(summary, groups)) return cannot_write(summary);
  PrintSummary(groups);
  std::printf("\nwrote %s/sweep_runs.csv (%zu runs) and %s/sweep_summary.csv\n", out.c_str(),
              rows.size(), out.c_str());
  if (plots) Plot(out, rows);
  return 0;
}

// The progress bar on stderr: redrawn in place on a terminal, a line per
// tenth of the work otherwise (logs of batch jobs).
class Progress {
 public:
  explicit Progress(size_t total)
      : total_(total), tty_(isatty(STDERR_FILENO) == 1), start_(Clock::now()) {}

  void Done() {
    std::lock_guard<std::mutex> lock(mutex_);
    ++done_;
    const int tenth = static_cast<int>(10 * done_ / std::max<size_t>(total_, 1));
    if (!tty_ && tenth == last_tenth_ && done_ != total_) return;
    last_tenth_ = tenth;
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    const double left = elapsed / done_ * (total_ - done_);
    const int width = 30, filled = static_cast<int>(width * done_ / std::max<size_t>(total_, 1));
    std::fprintf(stderr, "%s[%s%s] %zu/%zu draws, %.0f s elapsed, ~%.0f s left%s",
                 tty_ ? "\r" : "", std::string(filled, '#').c_str(),
                 std::string(width - filled, '.').c_str(), done_, total_, elapsed, left,
                 tty_ && done_ != total_ ? "" : "\n");
    std::fflush(stderr);
  }

 private:
  using Clock = std::chrono::steady_clock;
  std::mutex mutex_;
  size_t total_, done_ = 0;
  int last_tenth_ = 0;
  bool tty_;
  Clock::time_point start_;
};

// Every scenario and controller on draw d.
std::vector<SweepRow> RunDraw(const std::vector<ArmScenario>& scenarios, const SweepOptions& o,
                              long d) {
  std::vector<SweepRow> rows;
  const bool need_gps = AnyNeedsGps(o.controllers), need_sparse = AnySparse(o.controllers);
  std::string key;  // the GPs of the previous scenario, reused when they are the same
  ArmGpModels gps, sparse;
  for (const ArmScenario& s : scenarios) {
    std::array<double, kArmParameters> factors{};
    const TwoLinkArmParameters nominal =
        DrawMismatch(s.plant, s.sweep, o.seed, static_cast<std::uint64_t>(d), &factors);
    const std::string k = GpKey(s, nominal, "draw");
    if (need_gps && k != key) {
      gps = TrainGps(s, nominal);
      if (need_sparse) sparse = gps.Sparse(s.sparse_points);
      key = k;
    }
    ClosedLoop<TwoLinkArm> loop(TwoLinkArm(s.plant), s.reference, s.loop);
    for (const std::string& name : o.controllers) {
      auto c = MakeController(name, TwoLinkArm(nominal), IsSparse(name) ? &sparse : &gps, s);
      const ClosedLoopResult<TwoLinkArm>& r = loop.Run(c.get());
      SweepRow row;
      row.scenario = s.name;
      row.seed = o.seed;
      row.draw = d;
      row.controller = name;
      row.factors = factors;
      row.rmse_q1 = r.rmse[0];
      row.rmse_q2 = r.rmse[1];
      row.mean_ms = r.control_ms.mean;
      row.median_ms = r.control_ms.median;
      row.max_ms = r.control_ms.max;
      row.max_abs_tau1 = r.max_abs_tau[0];
      row.max_abs_tau2 = r.max_abs_tau[1];
      row.linearizations_mean = r.linearizations_mean;
      row.qp_iterations_mean = r.qp_iterations_mean;
      row.ipopt_iterations_mean = r.ipopt_iterations_mean;
      row.failures = r.failures;
      row.diverged = r.plant_diverged ? 1 : 0;
      rows.push_back(std::move(row));
    }
  }
  return rows;
}

}  // namespace

int RunSweep(const std::vector<ArmScenario>& scenarios, const SweepOptions& o) {
  std::vector<long> draws;
  for (long d = o.shard_index; d < o.draws; d += o.shard_count) draws.push_back(d);
  const int threads = o.threads > 0 ? o.threads : tbb::info::default_concurrency();
  std::fprintf(stderr,
               "sweep: %zu of %d draws (shard %d/%d, seed %llu), %zu scenario(s) x %zu "
               "controller(s), %d thread(s)\n",
               draws.size(), o.draws, o.shard_index, o.shard_count, o.seed, scenarios.size(),
               o.controllers.size(), threads);
  std::vector<std::vector<SweepRow>> results(draws.size());
  std::vector<std::string> errors(draws.size());
  Progress progress(draws.size());
  {
    // At most `threads` workers; each task writes only its own slot.
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, draws.size(), 1),
        [&](const tbb::blocked_range<size_t>& range) {
          for (size_t i = range.begin(); i != range.end(); ++i) {
            try {
              results[i] = RunDraw(scenarios, o, draws[i]);
            } catch (const std::exception& e) {
              errors[i] = e.what();
            }
            progress.Done();
          }
        },
        tbb::simple_partitioner());
  }
  std::vector<SweepRow> rows;
  int status = 0;
  for (size_t i = 0; i < draws.size(); ++i) {
    if (!errors[i].empty()) {
      std::fprintf(stderr, "nmpc_compare: draw %ld failed: %s\n", draws[i], errors[i].c_str());
      status = 1;
    }
    for (SweepRow& r : results[i]) rows.push_back(std::move(r));
  }
  SortRows(&rows);
  const int written = WriteOutputs(o.out, rows, o.plots);
  return written != 0 ? written : status;
}

int MergeSweeps(const std::vector<std::string>& inputs, const std::string& out, bool plots) {
  std::vector<SweepRow> rows;
  std::map<std::string, std::string> seen;  // scenario/draw/controller -> file
  std::string first;                        // the file of rows.front()
  try {
    for (const std::string& in : inputs) {
      const bool csv = in.size() > 4 && in.compare(in.size() - 4, 4, ".csv") == 0;
      const std::string path = csv ? in : in + "/sweep_runs.csv";
      for (SweepRow& r : ReadRuns(path)) {
        if (!rows.empty() && r.seed != rows.front().seed) {
          throw std::runtime_error(path + ": seed " + std::to_string(r.seed) + ", but " + first +
                                   " has seed " + std::to_string(rows.front().seed));
        }
        const std::string id =
            r.scenario + " draw " + std::to_string(r.draw) + " " + r.controller;
        const auto [it, fresh] = seen.emplace(id, path);
        if (!fresh) throw std::runtime_error(id + " is in both " + it->second + " and " + path);
        if (rows.empty()) first = path;
        rows.push_back(std::move(r));
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "nmpc_compare merge: %s\n", e.what());
    return 2;
  }
  if (rows.empty()) {
    std::fprintf(stderr, "nmpc_compare merge: the inputs hold no runs\n");
    return 2;
  }
  std::string why;
  if (!MakeDirectory(out, &why)) {
    std::fprintf(stderr, "nmpc_compare merge: %s\n", why.c_str());
    return 2;
  }
  SortRows(&rows);
  long max_draw = 0;
  for (const SweepRow& r : rows) max_draw = std::max(max_draw, r.draw);
  const size_t groups = Summarise(rows).size();
  if (rows.size() != groups * static_cast<size_t>(max_draw + 1)) {
    std::fprintf(stderr,
                 "nmpc_compare merge: warning: %zu runs, not one per draw 0..%ld of each of the "
                 "%zu scenario/controller pairs (a shard missing?)\n",
                 rows.size(), max_draw, groups);
  }
  return WriteOutputs(out, rows, plots);
}

}  // namespace nmpc::apps
