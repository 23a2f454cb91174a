// nmpc_check_jacobians: every Jacobian the toolkit computes with ceres::Jet,
// against central finite differences at many seeded random points.
//
//   nmpc_check_jacobians [--tol 1e-6] [--samples 200] [--seed 1] [--json FILE]
//   nmpc_check_jacobians --urdf FILE --tip LINK [--base LINK] [...]
//
// For each function it prints the largest absolute error, the largest
// relative error |ad - fd| / max(1, |fd|) (absolute floor 1, see
// nmpc/check/jacobian_check.h) and the entry where it occurs. Exit status:
// 0 all within --tol, 1 some function exceeds it, 2 bad command line or file.
// Functions: f, Phi (RK4 and Euler) of the arm (true and 30 % mismatched
// parameters) and the pendulum, split into d/dx and d/du; the Gauss-Newton
// NMPC's condensed sensitivity dr/dU of its residual over the horizon and
// its initial-value sensitivity dr/dx (the real-time iteration's); a
// trained GP's mean gradient by Jets and by the analytic path (and the two
// against each other); the GP-NMPC's condensed sensitivity. The GP mean
// carries rounding noise (about 1e-9 relative) that small steps amplify, so
// GP rows use larger central-difference steps: 1e-4 for the mean gradient,
// 4e-3 with one Richardson extrapolation for the GP-NMPC sensitivities.
// With --urdf, only the serial chain of that file (f and Phi, 1 to 7 joints,
// at points inside the file's limits): a file that cannot be read is status 2.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "common/cli.h"
#include "common/model_checks.h"

#include "nmpc/check/jacobian_check.h"
#include "nmpc/check/ocp_jacobian_check.h"
#include "nmpc/control/tracking_problem.h"
#include "nmpc/control/gauss_newton_nmpc.h"
#include "nmpc/model/autodiff_dynamics.h"
#include "nmpc/model/pendulum.h"
#include "nmpc/model/two_link_arm.h"
#include "nmpc/sim/paper_scenario.h"

namespace {

using nmpc::apps::AddModelChecks;
using nmpc::apps::Check;

struct Row {
  std::string function;
  nmpc::JacobianComparison cmp;
  bool passed = false;
};

// A GP trained on 300 points of the paper scenario's excitation run at 30 %
// mismatch (the forward residual of joint 1, ARD), and its mean gradient:
// the Jet path and the analytic path against finite differences, and against
// each other.
void AddGpChecks(const nmpc::ArmGpModels& gps, std::vector<Check>* checks) {
  auto gp = std::make_shared<nmpc::GaussianProcess>(gps.forward[0]);
  const int d = gp->input_dim();
  auto sample = [gp, d](std::mt19937* rng, Eigen::VectorXd* p) {
    std::normal_distribution<double> n(0.0, 1.0);
    p->resize(d);
    for (int j = 0; j < d; ++j) (*p)[j] = gp->input_mean()[j] + gp->input_std()[j] * n(*rng);
  };
  auto jet = [gp, d](const Eigen::VectorXd& p, Eigen::VectorXd* y, Eigen::MatrixXd* J) {
    using Jet = ceres::Jet<double, 6>;
    Jet x[6];
    for (int j = 0; j < d; ++j) x[j] = Jet(p[j], j);
    const Jet m = gp->Mean(x);
    *y = Eigen::VectorXd::Constant(1, m.a);
    if (J != nullptr) *J = m.v.transpose().head(d);
    return std::isfinite(m.a);
  };
  auto analytic = [gp, d](const Eigen::VectorXd& p, Eigen::VectorXd* y, Eigen::MatrixXd* J) {
    double m = 0.0;
    Eigen::VectorXd g(d);
    gp->MeanAndGradient(p.data(), &m, g.data());
    *y = Eigen::VectorXd::Constant(1, m);
    if (J != nullptr) *J = g.transpose();
    return std::isfinite(m);
  };
  for (int variant = 0; variant < 3; ++variant) {
    Check c;
    c.name = std::string("gp_fd_q1.mean_gradient_") +
             (variant == 0 ? "jet" : variant == 1 ? "analytic" : "analytic_vs_jet");
    c.input_size = d;
    c.output_size = 1;
    c.sample = sample;
    c.eval = variant == 0 ? std::function<bool(const Eigen::VectorXd&, Eigen::VectorXd*,
                                               Eigen::MatrixXd*)>(jet)
                          : analytic;
    c.fd_step = 1e-4;  // the GP mean's rounding noise makes smaller steps noisier
    if (variant == 2) {
      c.reference = [jet](const Eigen::VectorXd& p, Eigen::MatrixXd* J) {
        Eigen::VectorXd y;
        return jet(p, &y, J);
      };
    }
    c.blocks = {{"", d}};
    checks->push_back(c);
  }
}

// The Gauss-Newton NMPC's condensed sensitivity dr/dU (its residual's
// Jacobian through the whole prediction) and dr/dx, at random states, integral states,
// reference times and torque sequences; with the GP forward correction when
// `gps` is given.
void AddNmpcCheck(double delta, const nmpc::ArmGpModels* gps, std::vector<Check>* checks) {
  using Nmpc = nmpc::GaussNewtonNmpc<nmpc::TwoLinkArm>;
  struct Context {
    Nmpc nmpc;
    Eigen::Vector4d x;
    Eigen::Vector2d zeta;
    nmpc::ReferencePreview<nmpc::TwoLinkArm> preview;
  };
  const nmpc::GaussNewtonNmpcOptions options;
  const int p = options.horizon, nu = 2 * p, nr = 8 * p;
  auto ctx = std::make_shared<Context>(Context{
      Nmpc(nmpc::TwoLinkArm(nmpc::TwoLinkArmParameters().Scaled(delta)), options,
           gps ? gps->ForwardCorrection() : nullptr),
      Eigen::Vector4d::Zero(), Eigen::Vector2d::Zero(),
      nmpc::ReferencePreview<nmpc::TwoLinkArm>(p + 1)});
  Check c;
  c.name = std::string(gps ? "gp_nmpc_" : "nmpc_") + std::to_string(delta).substr(0, 3) +
           ".condensed_sensitivity";
  if (gps != nullptr) {
    c.fd_step = 4e-3;
    c.extrapolate = true;
  }
  c.input_size = nu + 4;
  c.output_size = nr;
  c.sample = [ctx, nu, p](std::mt19937* rng, Eigen::VectorXd* U) {
    std::uniform_real_distribution<double> angle(-M_PI, M_PI), rate(-3, 3), torque(-20, 20),
        zeta(-5, 5), time(0, 10);
    ctx->x << angle(*rng), angle(*rng), rate(*rng), rate(*rng);
    ctx->zeta << zeta(*rng), zeta(*rng);
    const auto ref = nmpc::PaperReference();
    const double t0 = time(*rng);
    for (int j = 0; j <= p; ++j) ctx->preview[j] = ref.Sample(t0 + 0.01 * j);
    U->resize(nu + 4);
    for (int i = 0; i < nu; ++i) (*U)[i] = torque(*rng);
    U->tail<4>() = ctx->x;
  };
  // p = (U, x): dr/dU and the initial-value sensitivity dr/dx of the
  // real-time iteration.
  c.eval = [ctx, nr, nu](const Eigen::VectorXd& p, Eigen::VectorXd* r, Eigen::MatrixXd* J) {
    r->resize(nr);
    const Eigen::Vector4d x = p.tail<4>();
    const Eigen::VectorXd U = p.head(nu);
    if (J == nullptr) return ctx->nmpc.Residual(x, ctx->zeta, ctx->preview, U, r, nullptr);
    Eigen::MatrixXd Ju(nr, nu);
    nmpc::TrackingResidual<nmpc::TwoLinkArm>::StateJacobian Jx(nr, 4);
    if (!ctx->nmpc.Residual(x, ctx->zeta, ctx->preview, U, r, &Ju, &Jx)) return false;
    J->resize(nr, nu + 4);
    *J << Ju, Jx;
    return true;
  };
  c.blocks = {{"_u", nu}, {"_x", 4}};
  checks->push_back(c);
}

// The paper's tracking problem as an OCP (control/tracking_problem.h):
// CheckOcpJacobians at random augmented states, torques and references,
// every entry's worst sample.
void AddTrackingProblemRows(const std::string& name, const nmpc::ArmGpModels* gps, int samples,
                            unsigned seed, double tol, std::vector<Row>* rows) {
  using Problem = nmpc::TrackingProblem<nmpc::TwoLinkArm>;
  const nmpc::GaussNewtonNmpcOptions o;
  const Problem problem(nmpc::TwoLinkArm(nmpc::TwoLinkArmParameters().Scaled(0.3)),
                        o.discretization, o.weights,
                        gps ? gps->ForwardCorrection() : nullptr);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> angle(-1.5, 1.5), rate(-2.0, 2.0), torque(-20.0, 20.0);
  std::vector<Row> mine;
  for (int s = 0; s < samples; ++s) {
    Eigen::Matrix<double, 6, 1> x;
    x << angle(rng), angle(rng), rate(rng), rate(rng), angle(rng), angle(rng);
    const Eigen::Vector2d u(torque(rng), torque(rng));
    Eigen::Vector4d p(angle(rng), angle(rng), rate(rng), rate(rng));
    // GP means carry rounding noise: a larger difference step there.
    const auto entries = nmpc::CheckOcpJacobians(problem, x, u, p, gps ? 1e-4 : 1e-6);
    if (mine.empty()) mine.resize(entries.size());
    for (size_t i = 0; i < entries.size(); ++i) {
      mine[i].function = name + "_" + entries[i].name;
      if (s == 0) mine[i].cmp = entries[i].cmp; else mine[i].cmp.Merge(entries[i].cmp);
    }
  }
  for (Row& r : mine) {
    r.passed = r.cmp.max_rel_err <= tol;
    rows->push_back(r);
  }
}

std::vector<Row> RunChecks(const std::vector<Check>& checks, int samples,
                           unsigned seed, double tol) {
  std::vector<Row> rows;
  for (const Check& c : checks) {
    std::mt19937 rng(seed);
    std::vector<nmpc::JacobianComparison> worst(c.blocks.size());
    bool failed_eval = false;
    for (int s = 0; s < samples; ++s) {
      Eigen::VectorXd p, y;
      Eigen::MatrixXd exact, approx;
      c.sample(&rng, &p);
      const nmpc::VectorFunction f = [&c](const Eigen::VectorXd& q, Eigen::VectorXd* out) {
        return c.eval(q, out, nullptr);
      };
      const bool ok =
          c.reference     ? c.reference(p, &approx)
          : c.extrapolate ? nmpc::ExtrapolatedCentralDifference(f, p, c.output_size, &approx,
                                                                c.fd_step)
                          : nmpc::CentralDifference(f, p, c.output_size, &approx, c.fd_step);
      if (!c.eval(p, &y, &exact) || !ok) {
        failed_eval = true;
        continue;
      }
      int col = 0;
      for (size_t b = 0; b < c.blocks.size(); ++b) {
        const int n = c.blocks[b].second;
        worst[b].Merge(nmpc::CompareJacobians(exact.middleCols(col, n),
                                              approx.middleCols(col, n)));
        col += n;
      }
    }
    for (size_t b = 0; b < c.blocks.size(); ++b) {
      Row r;
      r.function = c.name + c.blocks[b].first;
      r.cmp = worst[b];
      if (failed_eval) r.cmp.max_rel_err = r.cmp.max_abs_err = INFINITY;
      r.passed = r.cmp.max_rel_err <= tol;
      rows.push_back(r);
    }
  }
  return rows;
}

bool WriteJson(const std::string& path, const std::vector<Row>& rows, double tol) {
  std::ofstream out(path);
  if (!out) return false;
  auto num = [](double v) {
    if (!std::isfinite(v)) return std::string("null");
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6e", v);
    return std::string(buf);
  };
  out << "[\n";
  for (size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    out << "  {\"function\": \"" << r.function << "\", \"max_abs_err\": "
        << num(r.cmp.max_abs_err) << ", \"max_rel_err\": " << num(r.cmp.max_rel_err)
        << ", \"worst_entry\": [" << r.cmp.worst_row << ", " << r.cmp.worst_col
        << "], \"tol\": " << num(tol) << ", \"passed\": " << (r.passed ? "true" : "false")
        << "}" << (i + 1 < rows.size() ? "," : "") << "\n";
  }
  out << "]\n";
  return static_cast<bool>(out);
}

// Prints the table (and writes it as JSON); the exit status.
int Report(const std::vector<Row>& rows, int samples, unsigned seed, double tol,
           const std::string& json) {
  std::printf("%-34s %12s %12s %8s  %s\n", "function", "max_abs_err", "max_rel_err",
              "worst", "result");
  bool all = true;
  for (const Row& r : rows) {
    std::printf("%-34s %12.3e %12.3e  (%d,%d)  %s\n", r.function.c_str(), r.cmp.max_abs_err,
                r.cmp.max_rel_err, r.cmp.worst_row, r.cmp.worst_col,
                r.passed ? "ok" : "FAIL");
    all = all && r.passed;
  }
  std::printf("%zu functions, %d samples each, seed %u, tol %.1e: %s\n", rows.size(),
              samples, seed, tol, all ? "all passed" : "SOME FAILED");
  if (!json.empty() && !WriteJson(json, rows, tol)) {
    std::fprintf(stderr, "nmpc_check_jacobians: cannot write --json file '%s'\n",
                 json.c_str());
    return 2;
  }
  return all ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Checks every ceres::Jet Jacobian of the toolkit against central "
               "finite differences.",
               "nmpc_check_jacobians"};
  double tol = 1e-6;
  int samples = 200;
  unsigned seed = 1;
  std::string json;
  app.add_option("--tol", tol, "pass when max |ad - fd| / max(1, |fd|) <= tol")
      ->check(nmpc::apps::Finite())
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--samples", samples, "random points per function")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  app.add_option("--seed", seed, "seed of the random points")->capture_default_str();
  app.add_option("--json", json, "also write the table to this file as JSON");
  std::string urdf, tip, base;
  auto* urdf_flag = app.add_option("--urdf", urdf,
                                   "check only the serial chain of this URDF file (with --tip)");
  app.add_option("--tip", tip, "the chain's tip link in --urdf")->needs(urdf_flag);
  app.add_option("--base", base, "the chain's base link in --urdf (default: the root)")
      ->needs(urdf_flag);
  if (const auto status = nmpc::apps::Parse(app, argc, argv)) return *status;

  std::vector<Check> checks;
  std::vector<Row> rows;
  if (!urdf.empty()) {
    if (tip.empty()) {
      std::fprintf(stderr, "nmpc_check_jacobians: --urdf needs --tip LINK\n");
      return 2;
    }
    try {
      nmpc::apps::AddUrdfChecks(urdf, base, tip, &checks);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "nmpc_check_jacobians: %s\n", e.what());
      return 2;
    }
    rows = RunChecks(checks, samples, seed, tol);
    return Report(rows, samples, seed, tol, json);
  }
  AddModelChecks("arm", nmpc::TwoLinkArm(), &checks);
  AddModelChecks("arm_nominal_0.3",
                 nmpc::TwoLinkArm(nmpc::TwoLinkArmParameters().Scaled(0.3)), &checks);
  AddModelChecks("pendulum", nmpc::Pendulum(), &checks);
  AddNmpcCheck(0.0, nullptr, &checks);
  AddNmpcCheck(0.3, nullptr, &checks);
  nmpc::ExcitationOptions ex;
  ex.steps = 300;
  const nmpc::TwoLinkArm nominal(nmpc::TwoLinkArmParameters().Scaled(0.3));
  const nmpc::ArmGpModels gps = nmpc::TrainArmGps(
      nmpc::CollectArmTrainingData(nmpc::TwoLinkArm(), nominal, ex), nmpc::PaperGpOptions());
  AddGpChecks(gps, &checks);
  AddNmpcCheck(0.3, &gps, &checks);

  rows = RunChecks(checks, samples, seed, tol);
  AddTrackingProblemRows("ocp_tracking", nullptr, samples, seed, tol, &rows);
  AddTrackingProblemRows("ocp_tracking_gp", &gps, samples, seed, tol, &rows);
  return Report(rows, samples, seed, tol, json);
}
