// No heap allocation inside a control step, after set-up, for every
// controller: counted by a replaced global operator new and (outside
// AddressSanitizer, which owns malloc) a replaced malloc/calloc/realloc
// that forward to glibc, plus Eigen's own run-time no-malloc check.
#include <cstddef>

namespace {
bool g_counting = false;
long g_allocations = 0;
long g_eigen_violations = 0;  // Eigen's checks, active here even under NDEBUG
}  // namespace

#define EIGEN_RUNTIME_NO_MALLOC
#define eigen_assert(x) \
  do {                  \
    if (!(x)) ++g_eigen_violations; \
  } while (false)

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "nmpc/control/gauss_newton_nmpc.h"
#include "nmpc/control/hybrid_mpc.h"
#include "nmpc/control/ocp_nmpc.h"
#include "nmpc/control/pd_id.h"
#ifdef NMPC_HAVE_IPOPT
#include "nmpc/ipopt/ipopt_nmpc.h"
#endif
#include "nmpc/sim/gp_training.h"
#include "common/pendulum_problem.h"
#include "nmpc/ocp/sqp_solver.h"
#include "nmpc/sim/paper_scenario.h"

void* operator new(std::size_t n) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

#if !defined(__SANITIZE_ADDRESS__)
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* malloc(std::size_t n) {
  if (g_counting) ++g_allocations;
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t s) {
  if (g_counting) ++g_allocations;
  return __libc_calloc(n, s);
}
void* realloc(void* p, std::size_t n) {
  if (g_counting) ++g_allocations;
  return __libc_realloc(p, n);
}
}
#endif

namespace nmpc {
namespace {

// Runs `steps` control steps of the paper scenario with allocation counting
// on around both phases of each step (Prepare, then Feedback: what Step()
// does) and the plant update; returns the allocations seen.
long CountAllocations(Controller<TwoLinkArm>* c, int steps) {
  const SinusoidReference<TwoLinkArm> ref = PaperReference();
  const TwoLinkArm plant;
  const Discretization plant_d{0.01, 10, IntegrationMethod::kRk4};
  ReferencePreview<TwoLinkArm> preview(c->horizon() + 1);
  Eigen::Vector4d x = PaperLoopOptions().x0, next;
  Eigen::Vector2d tau;
  long seen = 0;
  for (int k = 0; k < steps; ++k) {
    for (size_t j = 0; j < preview.size(); ++j) preview[j] = ref.Sample(0.01 * (k + j));
    g_allocations = 0;
    g_counting = true;
    Eigen::internal::set_is_malloc_allowed(k < 2);  // the first steps may warm up
    c->Prepare(preview);
    const StepSummary s = c->Feedback(x, preview, &tau);
    Discretize(plant, plant_d, x.data(), tau.data(), next.data());
    Eigen::internal::set_is_malloc_allowed(true);
    g_counting = false;
    EXPECT_FALSE(IsFailure(s.status)) << "step " << k;
    if (k >= 2) seen += g_allocations;
    x = next;
  }
  return seen;
}

TEST(NoAllocation, CountersSeeAnAllocation) {
  g_allocations = 0;
  g_counting = true;
  auto* boxed = new int(3);
  g_counting = false;
  EXPECT_GE(g_allocations, 1);  // new, and malloc under it where counted
  delete boxed;

  g_eigen_violations = 0;
  g_allocations = 0;
  g_counting = true;
  Eigen::internal::set_is_malloc_allowed(false);
  Eigen::VectorXd v(100);
  Eigen::internal::set_is_malloc_allowed(true);
  g_counting = false;
  EXPECT_EQ(g_eigen_violations, 1);
#if !defined(__SANITIZE_ADDRESS__)
  EXPECT_EQ(g_allocations, 1);  // Eigen allocates with malloc
#endif
  g_eigen_violations = 0;
  v.setZero();
}

// The paper's NMPC on the OCP layer: converged and real-time iteration,
// without and with torque limits (the input-box QP), and with the interior
// point forced for the box.
TEST(NoAllocation, OcpNmpc) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  for (bool rti : {false, true}) {
    for (const char* scenario : {"paper", "torque_limited"}) {
      GaussNewtonNmpcOptions o;
      o.real_time_iteration = rti;
      o.torque_limit = ScenarioTorqueLimit(scenario);
      OcpNmpc<TwoLinkArm> c(nominal, o);
      g_eigen_violations = 0;
      EXPECT_EQ(CountAllocations(&c, 300), 0) << rti << " " << scenario;
      EXPECT_EQ(g_eigen_violations, 0) << rti << " " << scenario;
    }
  }
}

// The SQP's own loop on a problem, converged and real-time, from x.
template <class Problem>
void ExpectSqpAllocatesNothing(const Problem& problem, const OcpConstraints<Problem>& c,
                               const Eigen::Matrix<double, Problem::kNx, 1>& start) {
  // Converged and real-time iteration, each QP by the Riccati recursion and
  // condensed (SqpOptions::condensing).
  for (int mode = 0; mode < 4; ++mode) {
    const bool rti = mode % 2 == 1, condensing = mode >= 2;
    SqpOptions o;
    o.horizon = 20;
    o.real_time_iteration = rti;
    o.condensing = condensing;
    SqpSolver<Problem> s(problem, c, o);
    for (int k = 0; k <= o.horizon; ++k) s.SetParameter(k, Eigen::Matrix<double, 1, 1>(1.0));
    Eigen::Matrix<double, Problem::kNx, 1> x = start, next;
    long seen = 0;
    g_eigen_violations = 0;
    for (int k = 0; k < 100; ++k) {
      g_allocations = 0;
      g_counting = true;
      Eigen::internal::set_is_malloc_allowed(k < 2);
      if (rti) {
        s.Prepare();
        s.Feedback(x);
      } else {
        s.Solve(x);
      }
      s.ShiftWarmStart();
      Eigen::internal::set_is_malloc_allowed(true);
      g_counting = false;
      EXPECT_FALSE(IsFailure(s.summary().status)) << k << " " << s.summary().message;
      if (k >= 2) seen += g_allocations;
      problem.Dynamics(x.data(), s.command().data(), nullptr, next.data());
      x = next;
    }
    EXPECT_EQ(seen, 0) << "rti " << rti << ", condensing " << condensing;
    EXPECT_EQ(g_eigen_violations, 0) << "rti " << rti << ", condensing " << condensing;
  }
}

// A general problem with state bounds and a path constraint (the interior
// point in the Riccati recursion, on fixed sizes).
TEST(NoAllocation, SqpSolverWithInequalities) {
  OcpConstraints<PendulumTracking> c;
  c.BoundInput(0, -8.0, 8.0);
  c.BoundState(1, -2.0, 2.0);
  c.BoundPath(0, -5.0, 5.0).Soft(10.0, 10.0);
  ExpectSqpAllocatesNothing(PendulumTracking{}, c, Eigen::Vector2d(-M_PI / 2, 0.0));
}

// Five pendulums coupled by springs, each with its torque, tracking the
// angle p[0]: 10 states and 5 inputs, large enough for the library's
// dynamic-size Riccati engine (riccati_qp.h), which must not allocate
// either.
struct CoupledPendulums {
  static constexpr int kBodies = 5;
  static constexpr int kNx = 2 * kBodies, kNu = kBodies, kNr = 3 * kBodies,
                       kNrN = 2 * kBodies, kNp = 1, kNh = 1;
  template <typename T>
  bool Dynamics(const T* x, const T* u, const double*, T* x_next) const {
    using std::sin;
    const double dt = 0.05;
    for (int i = 0; i < kBodies; ++i) {
      const T left = i > 0 ? x[i - 1] - x[i] : T(0.0);
      const T right = i + 1 < kBodies ? x[i + 1] - x[i] : T(0.0);
      const T ddq = -9.81 * sin(x[i]) - 0.2 * x[kBodies + i] + 4.0 * (left + right) + u[i];
      x_next[kBodies + i] = x[kBodies + i] + dt * ddq;
      x_next[i] = x[i] + dt * x_next[kBodies + i];
    }
    return true;
  }
  template <typename T>
  bool Residual(const T* x, const T* u, const double* p, T* r) const {
    for (int i = 0; i < kBodies; ++i) {
      r[i] = 3.0 * (x[i] - p[0]);
      r[kBodies + i] = 0.5 * x[kBodies + i];
      r[2 * kBodies + i] = 0.3 * u[i];
    }
    return true;
  }
  template <typename T>
  bool TerminalResidual(const T* x, const double* p, T* r) const {
    for (int i = 0; i < kBodies; ++i) {
      r[i] = 10.0 * (x[i] - p[0]);
      r[kBodies + i] = 2.0 * x[kBodies + i];
    }
    return true;
  }
  template <typename T>
  bool PathConstraint(const T* x, const T* u, const double*, T* h) const {
    using std::cos;
    h[0] = T(0.0);
    for (int i = 0; i < kBodies; ++i) h[0] += u[i] * cos(x[i]);
    return true;
  }
};

TEST(NoAllocation, SqpSolverOnTheDynamicSizeRiccatiEngine) {
  using Qp = SqpSolver<CoupledPendulums>::Qp;
  static_assert(std::is_base_of_v<
                internal::RiccatiEngine<Eigen::Dynamic, Eigen::Dynamic, Eigen::Dynamic>, Qp>);
  OcpConstraints<CoupledPendulums> c;
  for (int i = 0; i < CoupledPendulums::kBodies; ++i) {
    c.BoundInput(i, -8.0, 8.0);
    c.BoundState(CoupledPendulums::kBodies + i, -2.0, 2.0);
  }
  c.BoundPath(0, -20.0, 20.0).Soft(10.0, 10.0);
  Eigen::Matrix<double, 10, 1> x = Eigen::Matrix<double, 10, 1>::Zero();
  x.head<5>().setConstant(-M_PI / 2);
  ExpectSqpAllocatesNothing(CoupledPendulums{}, c, x);
  // And with the input bounds only (the projected Newton method).
  OcpConstraints<CoupledPendulums> inputs;
  for (int i = 0; i < CoupledPendulums::kBodies; ++i) inputs.BoundInput(i, -8.0, 8.0);
  ExpectSqpAllocatesNothing(CoupledPendulums{}, inputs, x);
}

// The GP controllers' models: GPs of 300 points (the step's work is the
// same code at any size) and their 100-point subsets for the *_sparse ones.
const ArmGpModels& SmallGps() {
  static const ArmGpModels m = [] {
    ExcitationOptions o;
    o.steps = 300;
    return TrainArmGps(CollectArmTrainingData(TwoLinkArm(),
                                              TwoLinkArm(TwoLinkArmParameters().Scaled(0.2)), o),
                       PaperGpOptions());
  }();
  return m;
}
const ArmGpModels& SparseGps() {
  static const ArmGpModels m = SmallGps().Sparse(100);
  return m;
}

std::unique_ptr<Controller<TwoLinkArm>> Make(const std::string& name, const char* scenario) {
  return MakeArmController(name, TwoLinkArm(TwoLinkArmParameters().Scaled(0.2)),
                           IsSparse(name) ? &SparseGps() : &SmallGps(),
                           ScenarioTorqueLimit(scenario));
}

// Every controller of the comparison (nmpc_compare's list but the Ipopt
// ones: Ipopt allocates inside every solve, its vectors and MUMPS'
// workspace, which no option turns off), without and with the torque
// limits.
TEST(NoAllocation, EveryControllerWithAndWithoutTorqueLimits) {
  for (const std::string& name : ArmControllerNames()) {
    for (const char* scenario : {"paper", "torque_limited"}) {
      auto c = Make(name, scenario);
      g_eigen_violations = 0;
      EXPECT_EQ(CountAllocations(c.get(), NeedsGps(name) ? 200 : 500), 0) << name << " " << scenario;
      EXPECT_EQ(g_eigen_violations, 0) << name << " " << scenario;
    }
  }
}

#ifdef NMPC_HAVE_IPOPT
// Where a dependency allocates: Ipopt, on every solve (its iterate vectors,
// MUMPS' workspace). A measurement, printed for docs/comparison.md, not a
// check: the count is Ipopt's, not ours to bound.
TEST(NoAllocation, IpoptAllocatesInsideEverySolve) {
  for (const char* scenario : {"paper", "torque_limited"}) {
    IpoptNmpcOptions o;
    o.torque_limit = ScenarioTorqueLimit(scenario);
    IpoptNmpc<TwoLinkArm> c(TwoLinkArm(TwoLinkArmParameters().Scaled(0.2)), o);
    const long seen = CountAllocations(&c, 52);
    std::printf("IpoptNmpc (%s): %.0f heap allocations a step inside Ipopt\n", scenario,
                static_cast<double>(seen) / 50.0);
  }
}
#endif

TEST(NoAllocation, OcpGpNmpc) {
  const TwoLinkArm nominal(TwoLinkArmParameters().Scaled(0.2));
  for (bool rti : {false, true}) {
    GaussNewtonNmpcOptions o;
    o.real_time_iteration = rti;
    OcpNmpc<TwoLinkArm> c(nominal, o, SmallGps().ForwardCorrection());
    g_eigen_violations = 0;
    EXPECT_EQ(CountAllocations(&c, 200), 0) << "ocp gp_nmpc " << rti;
    EXPECT_EQ(g_eigen_violations, 0) << "ocp gp_nmpc " << rti;
  }
}

// Soak: every controller but the Ipopt ones on the paper's (periodic)
// reference for many control steps, 20 % mismatch, without and with the
// torque limits. No step allocates, every torque is finite (and within the
// limits when there are limits), the tracking error stays bounded.
// NMPC_SOAK_STEPS sets the length: 20000 by default (ctest; the GP
// controllers a tenth of it), 1000000 by scripts/soak.sh.
struct SoakBound {
  const char* name;
  double paper, limited;  // rad: the largest |e| after 5 s may not exceed these
};

// 1.25 x the largest error after the first 5 s that 20 000 steps measured
// (the GP ones: 2 000 steps), so that a controller that drifts fails.
// gp_mpc and gp_mpc_sparse under the limits have no bound: they lose the
// arm (41 rad after 5 s; issue 14's constrained GP-MPC item, open).
constexpr double kNone = INFINITY;
constexpr SoakBound kSoakBounds[] = {
    {"pd_id", 1.25 * 0.874, 1.25 * 0.874},
    {"mpc", 1.25 * 0.032, 1.25 * 0.125},
    {"nmpc", 1.25 * 0.160, 1.25 * 0.134},
    {"gp_id", 1.25 * 0.304, 1.25 * 0.304},
    {"gp_mpc", 1.25 * 0.056, kNone},
    {"gp_nmpc", 1.25 * 0.102, 1.25 * 0.076},
    {"gp_id_sparse", 1.25 * 0.724, 1.25 * 0.724},
    {"gp_mpc_sparse", 1.25 * 0.054, kNone},
    {"gp_nmpc_sparse", 1.25 * 0.102, 1.25 * 0.076},
    {"nmpc_rti", 1.25 * 0.160, 1.25 * 0.134},
    {"gp_nmpc_rti", 1.25 * 0.102, 1.25 * 0.076},
};

TEST(Soak, EveryControllerRunsLongWithoutAllocatingOrDrifting) {
  long steps = 20000;
  if (const char* env = std::getenv("NMPC_SOAK_STEPS")) steps = std::atol(env);
  ASSERT_GT(steps, 1000) << "NMPC_SOAK_STEPS";
  const SinusoidReference<TwoLinkArm> ref = PaperReference();
  const TwoLinkArm plant;
  const Discretization plant_d{0.01, 10, IntegrationMethod::kRk4};
  for (const std::string& name : ArmControllerNames()) {
    for (const char* scenario : {"paper", "torque_limited"}) {
      const long n = NeedsGps(name) ? steps / 10 : steps;
      auto c = Make(name, scenario);
      const Eigen::Vector2d limit = ScenarioLoopOptions(scenario).torque_limit;
      ReferencePreview<TwoLinkArm> preview(c->horizon() + 1);
      Eigen::Vector4d x = PaperLoopOptions().x0, next;
      Eigen::Vector2d tau;
      long allocations = 0, failures = 0, bad_torques = 0;
      double max_error = 0.0, max_torque = 0.0;
      for (long k = 0; k < n; ++k) {
        for (size_t j = 0; j < preview.size(); ++j) {
          preview[j] = ref.Sample(0.01 * static_cast<double>(k + static_cast<long>(j)));
        }
        g_allocations = 0;
        g_counting = k >= 2;
        c->Prepare(preview);
        const StepSummary s = c->Feedback(x, preview, &tau);
        g_counting = false;
        allocations += g_allocations;
        if (IsFailure(s.status)) ++failures;
        if (!tau.allFinite() || tau.cwiseAbs().maxCoeff() > 1e3 ||
            (tau.cwiseAbs().array() > limit.array()).any()) {
          ++bad_torques;
        }
        max_torque = std::max(max_torque, tau.cwiseAbs().maxCoeff());
        if (k >= 500) {
          max_error = std::max(max_error, (preview[0].q - x.head<2>()).cwiseAbs().maxCoeff());
        }
        ASSERT_TRUE(Discretize(plant, plant_d, x.data(), tau.data(), next.data()));
        ASSERT_TRUE(next.allFinite()) << name << " step " << k;
        x = next;
      }
      EXPECT_EQ(allocations, 0) << name << " " << scenario;
      EXPECT_EQ(failures, 0) << name << " " << scenario;
      EXPECT_EQ(bad_torques, 0) << name << " " << scenario;
      int bounds = 0;
      for (const SoakBound& b : kSoakBounds) {
        if (name != b.name) continue;
        ++bounds;
        EXPECT_LT(max_error, scenario[0] == 'p' ? b.paper : b.limited) << name << " " << scenario;
      }
      EXPECT_EQ(bounds, 1) << name << ": give it a bound";
      std::printf("soak %-15s %-14s %ld steps: max |e| %.3f rad after 5 s, max |tau| %.1f N m\n",
                  name.c_str(), scenario, n, max_error, max_torque);
    }
  }
}

}  // namespace
}  // namespace nmpc
