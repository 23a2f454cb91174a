// How the cost grows with the joints: the shipped, hand-written two-link arm
// against serial chains read from URDF files with 2 (the same arm), 3 (the
// Panda's first three joints) and 7 joints (the whole Panda, with its rotor
// inertias). Per model, medians of
//   xdot + J: the model's xdot with its Jet Jacobian (AutoDiffDynamics),
//   rk4 + J:  one RK4 step with its Jacobian (the prediction's interval),
//   nmpc:     a converged Gauss-Newton NMPC step (condensed, horizon 10,
//             one RK4 step per 10 ms interval, the paper's weights per joint),
//   rti:      a real-time-iteration step, and its feedback phase alone,
// the NMPC ones over a closed loop of `steps` periods tracking a sinusoid of
// 0.3 rad per joint about the Panda's classic pose (the paper's reference
// on the two-link arms) with a 10 % model mismatch (masses, centres of mass,
// inertias and friction; the link lengths kept), best of `passes` runs.
//
//   build/tests/bench/nmpc_joints_bench [--passes 2] [--steps 500]
//   (scripts/bench.sh runs it)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "common/machine.h"
#include "nmpc/control/gauss_newton_nmpc.h"
#include "nmpc/model/autodiff_dynamics.h"
#include "nmpc/model/two_link_arm.h"
#include "nmpc/sim/closed_loop.h"
#include "nmpc/sim/paper_scenario.h"
#include "nmpc/urdf/urdf_chain.h"

namespace {

// Median of `rounds` timings of `batch` calls, in microseconds per call.
template <class F>
double MedianUs(F&& f, int batch = 200, int rounds = 31) {
  std::vector<double> t;
  for (int r = 0; r < rounds; ++r) {
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < batch; ++i) f();
    t.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() -
                                                          start)
                    .count() /
                batch);
  }
  std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
  return t[t.size() / 2];
}

struct Row {
  double xdot_us = 0, rk4_us = 0, nmpc_us = 0, rti_us = 0, feedback_us = 0;
  double nmpc_rmse = 0, rti_rmse = 0, linearizations = 0;
};

template <class Model>
Row Measure(const Model& plant, const Model& nominal,
            const nmpc::SumOfSinesReference<Model>& reference, int steps, int passes) {
  constexpr int N = Model::kNq;
  Row row;
  {
    using Dyn = nmpc::AutoDiffDynamics<Model>;
    Dyn dyn(nominal, nmpc::Discretization{});
    typename Dyn::State x, out;
    x << reference.Sample(0.3).q, reference.Sample(0.3).dq;
    typename Dyn::Input u = nmpc::JointVector<Model, double>::Constant(1.0);
    typename Dyn::StateMatrix A;
    typename Dyn::InputMatrix B;
    double sink = 0.0;
    row.xdot_us = MedianUs([&] {
      dyn.Continuous(x, u, &out, &A, &B);
      sink += A(0, 0);
    });
    row.rk4_us = MedianUs([&] {
      dyn.Discrete(x, u, &out, &A, &B);
      sink += A(0, 0);
    });
    if (sink == 12345.678) std::printf(" ");
  }
  nmpc::ClosedLoopOptions<Model> lo;
  lo.steps = steps;
  lo.x0 << reference.Sample(0.0).q, reference.Sample(0.0).dq;
  nmpc::ClosedLoop<Model> loop(plant, reference, lo);
  nmpc::GaussNewtonNmpcOptions o;
  o.weights.state.resize(3 * N);
  o.weights.state << Eigen::VectorXd::Constant(N, 5000.0), Eigen::VectorXd::Constant(N, 20.0),
      Eigen::VectorXd::Constant(N, 0.5);
  o.weights.input = Eigen::VectorXd::Constant(N, 0.1);
  o.transcription = nmpc::GaussNewtonNmpcOptions::Transcription::kCondensed;
  for (bool rti : {false, true}) {
    o.real_time_iteration = rti;
    nmpc::GaussNewtonNmpc<Model> c(nominal, o);
    double best = 1e300, feedback = 0, rmse = 0, lin = 0;
    for (int p = 0; p < passes; ++p) {
      const auto& run = loop.Run(&c);
      if (1e3 * run.control_ms.median < best) {
        best = 1e3 * run.control_ms.median;
        feedback = 1e3 * run.feedback_ms.median;
        rmse = run.rmse.maxCoeff();
        lin = run.linearizations_mean;
      }
      if (run.failures > 0 || run.plant_diverged) {
        std::printf("  (%s: %d failed steps%s)\n", rti ? "rti" : "nmpc", run.failures,
                    run.plant_diverged ? ", plant diverged" : "");
      }
    }
    if (rti) {
      row.rti_us = best;
      row.feedback_us = feedback;
      row.rti_rmse = rmse;
    } else {
      row.nmpc_us = best;
      row.nmpc_rmse = rmse;
      row.linearizations = lin;
    }
  }
  return row;
}

void Print(const char* name, int joints, const Row& r);

// The Panda's first N joints (to `tip`) with their rotor inertias, tracking
// 0.3 rad sinusoids about the classic pose.
template <int N>
void PandaRow(const char* name, const char* tip, const std::string& dir, int steps, int passes) {
  Eigen::Matrix<double, 7, 1> classic, armature;
  classic << 0.0, -M_PI / 4, 0.0, -3 * M_PI / 4, 0.0, M_PI / 2, M_PI / 4;
  armature << 0.6057, 0.6057, 0.4625, 0.4625, 0.2055, 0.2055, 0.2055;
  nmpc::UrdfChainOptions options;
  options.tip = tip;
  options.armature.assign(armature.data(), armature.data() + N);
  const nmpc::SerialChainDescription d =
      nmpc::ReadUrdfChain(dir + "/panda.urdf", options).description;
  nmpc::SumOfSinesReference<nmpc::SerialChain<N>> r;
  r.offset = classic.head<N>();
  nmpc::SinusoidReference<nmpc::SerialChain<N>> s;
  s.amplitude.setConstant(0.3);
  r.sines = {s};
  Print(name, N,
        Measure<nmpc::SerialChain<N>>(nmpc::SerialChain<N>(d), nmpc::SerialChain<N>(d.Scaled(0.1)),
                                      r, steps, passes));
}

void Print(const char* name, int joints, const Row& r) {
  std::printf("%-22s %6d %9.2f %9.2f %10.1f %6.2f %10.1f %9.1f %11.4f %10.4f\n", name, joints,
              r.xdot_us, r.rk4_us, r.nmpc_us, r.linearizations, r.rti_us, r.feedback_us,
              r.nmpc_rmse, r.rti_rmse);
}

}  // namespace

int main(int argc, char** argv) {
  int passes = 2, steps = 500;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--passes")) passes = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--steps")) steps = std::atoi(argv[i + 1]);
  }
  if (passes < 1 || steps < 1) {
    std::fprintf(stderr, "nmpc_joints_bench: --passes and --steps must be >= 1\n");
    return 2;
  }
  const std::string dir = NMPC_URDF_DIR;
  std::printf("machine: %s; medians; nmpc and rti over %d closed-loop steps, best of %d\n",
              nmpc::testing::CpuName().c_str(), steps, passes);
  std::printf("%-22s %6s %9s %9s %10s %6s %10s %9s %11s %10s\n", "model", "joints",
              "xdot+J us", "rk4+J us", "nmpc us", "lin", "rti us", "fb us", "nmpc rmse",
              "rti rmse");

  using nmpc::SerialChain;
  {
    // The URDF rows' mismatch (SerialChainDescription::Scaled): masses,
    // centres of mass, inertias and friction, not the link lengths.
    nmpc::TwoLinkArmParameters p;
    for (double* v : {&p.m1, &p.m2, &p.lc1, &p.lc2, &p.I1, &p.I2, &p.b1, &p.b2}) *v *= 1.1;
    const nmpc::TwoLinkArm plant, nominal(p);
    Print("TwoLinkArm (by hand)", 2,
          Measure<nmpc::TwoLinkArm>(plant, nominal, nmpc::PaperReference(), steps, passes));
  }
  nmpc::UrdfChainOptions options;
  {
    options.tip = "tip";
    const nmpc::SerialChainDescription d =
        nmpc::ReadUrdfChain(dir + "/two_link_arm.urdf", options).description;
    nmpc::SinusoidReference<SerialChain<2>> s;
    s.amplitude << M_PI / 3, M_PI / 6;
    Print("two_link_arm.urdf", 2,
          Measure<SerialChain<2>>(SerialChain<2>(d), SerialChain<2>(d.Scaled(0.1)), s, steps,
                                  passes));
  }
  PandaRow<3>("panda.urdf (joints 1-3)", "panda_link3", dir, steps, passes);
  PandaRow<7>("panda.urdf", "panda_link8", dir, steps, passes);
  return 0;
}
