// RiccatiQp (and its condensed mode) against independent references: the dense KKT system of the same
// QP assembled and solved by Eigen (no inequalities), and the KKT conditions
// of the inequality-constrained QP checked densely on the assembled data.
#include "nmpc/ocp/riccati_qp.h"
#include "nmpc/common/small_products.h"

#include <limits>
#include <random>

#include <Eigen/Dense>
#include <gtest/gtest.h>

namespace nmpc {
namespace {

constexpr int kNx = 3, kNu = 2, kNg = 4, kN = 6;
// Every test runs on both engines: the fixed-size one these small sizes
// select, and the dynamic-size one the library compiles for large problems.
using FixedQp = RiccatiQp<kNx, kNu, kNg>;
static_assert(kRiccatiFixedSizes<kNx, kNu, kNg>);
struct DynamicQp : internal::RiccatiEngine<Eigen::Dynamic, Eigen::Dynamic, Eigen::Dynamic> {
  explicit DynamicQp(int horizon) : RiccatiEngine(horizon, kNx, kNu, kNg) {}
};
static_assert(!kRiccatiFixedSizes<14, 7, 21>);
static_assert(std::is_base_of_v<DynamicQp::RiccatiEngine, RiccatiQp<14, 7, 21>>);

// And both with condensing: the states eliminated, the dense QP in the
// inputs solved (riccati_qp.h DenseCondensing), the same solution.
struct CondensedFixedQp : FixedQp {
  explicit CondensedFixedQp(int horizon) : FixedQp(horizon) { EnableCondensing(); }
};
struct CondensedDynamicQp : DynamicQp {
  explicit CondensedDynamicQp(int horizon) : DynamicQp(horizon) { EnableCondensing(); }
};

template <class Qp>
class RiccatiQpTest : public ::testing::Test {};
using Engines = ::testing::Types<FixedQp, DynamicQp, CondensedFixedQp, CondensedDynamicQp>;
TYPED_TEST_SUITE(RiccatiQpTest, Engines);

// A random convex stage QP with stable-ish dynamics.
template <class Qp>
void RandomProblem(Qp* qp, std::mt19937* rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  auto random = [&](auto* m) {
    for (int i = 0; i < m->rows(); ++i)
      for (int j = 0; j < m->cols(); ++j) (*m)(i, j) = n(*rng);
  };
  for (int k = 0; k <= kN; ++k) {
    typename Qp::Stage& st = qp->stage(k);
    Eigen::Matrix<double, kNx + kNu, kNx + kNu> L;
    random(&L);
    Eigen::Matrix<double, kNx + kNu, kNx + kNu> H = L * L.transpose();
    H.diagonal().array() += 0.5;
    st.Q = H.topLeftCorner<kNx, kNx>();
    st.S = H.bottomLeftCorner<kNu, kNx>();
    st.R = H.bottomRightCorner<kNu, kNu>();
    random(&st.q);
    random(&st.r);
    random(&st.A);
    st.A *= 0.5;
    random(&st.B);
    random(&st.b);
    if (k == kN) {
      st.S.setZero();
      st.R.setZero();
      st.r.setZero();
    }
  }
  random(&qp->initial_state());
}

// Variable order: x_0 .. x_N, u_0 .. u_{N-1}.
int Xi(int k) { return k * kNx; }
int Ui(int k) { return (kN + 1) * kNx + k * kNu; }
constexpr int kNv = (kN + 1) * kNx + kN * kNu;
constexpr int kNe = (kN + 1) * kNx;

struct Dense {
  Eigen::MatrixXd H, E, G;  // cost Hessian, equalities E w = e, rows G w
  Eigen::VectorXd g, e, lo, hi;
};

template <class Qp>
Dense Assemble(Qp& qp) {
  Dense d;
  d.H.setZero(kNv, kNv);
  d.g.setZero(kNv);
  d.E.setZero(kNe, kNv);
  d.e.setZero(kNe);
  d.G.setZero((kN + 1) * kNg, kNv);
  d.lo.setZero((kN + 1) * kNg);
  d.hi.setZero((kN + 1) * kNg);
  d.E.block(0, Xi(0), kNx, kNx).setIdentity();
  d.e.head(kNx) = qp.initial_state();
  for (int k = 0; k <= kN; ++k) {
    const typename Qp::Stage& st = qp.stage(k);
    d.H.block(Xi(k), Xi(k), kNx, kNx) = st.Q;
    d.g.segment(Xi(k), kNx) = st.q;
    d.G.block(k * kNg, Xi(k), kNg, kNx) = st.C;
    d.lo.segment(k * kNg, kNg) = st.lo;
    d.hi.segment(k * kNg, kNg) = st.hi;
    if (k == kN) continue;
    d.G.block(k * kNg, Ui(k), kNg, kNu) = st.D;
    d.H.block(Ui(k), Ui(k), kNu, kNu) = st.R;
    d.H.block(Ui(k), Xi(k), kNu, kNx) = st.S;
    d.H.block(Xi(k), Ui(k), kNx, kNu) = st.S.transpose();
    d.g.segment(Ui(k), kNu) = st.r;
    // x_{k+1} - A x_k - B u_k = b_k
    const int row = (k + 1) * kNx;
    d.E.block(row, Xi(k + 1), kNx, kNx).setIdentity();
    d.E.block(row, Xi(k), kNx, kNx) = -st.A;
    d.E.block(row, Ui(k), kNx, kNu) = -st.B;
    d.e.segment(row, kNx) = st.b;
  }
  return d;
}

// The equality-constrained QP's primal and dual solution by the dense KKT
// system [H E'; E 0] [w; -y] = [-g; e] (the rows ignored).
Eigen::VectorXd SolveDenseKkt(const Dense& d) {
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(kNv + kNe, kNv + kNe);
  K.topLeftCorner(kNv, kNv) = d.H;
  K.topRightCorner(kNv, kNe) = d.E.transpose();
  K.bottomLeftCorner(kNe, kNv) = d.E;
  Eigen::VectorXd rhs(kNv + kNe);
  rhs << -d.g, d.e;
  return K.fullPivLu().solve(rhs);
}

template <class Qp>
Eigen::VectorXd Primal(const Qp& qp) {
  Eigen::VectorXd w(kNv);
  for (int k = 0; k <= kN; ++k) {
    w.segment(Xi(k), kNx) = qp.x(k);
    if (k < kN) w.segment(Ui(k), kNu) = qp.u(k);
  }
  return w;
}

TYPED_TEST(RiccatiQpTest, EqualityConstrainedQpEqualsDenseKkt) {
  using Qp = TypeParam;
  std::mt19937 rng(3);
  for (int trial = 0; trial < 5; ++trial) {
    Qp qp(kN);
    RandomProblem(&qp, &rng);
    const Eigen::VectorXd sol = SolveDenseKkt(Assemble(qp));
    const RiccatiQpInfo info = qp.Solve({});
    ASSERT_TRUE(info.converged) << info.message;
    EXPECT_EQ(info.iterations, 1);
    EXPECT_LT((Primal(qp) - sol.head(kNv)).template lpNorm<Eigen::Infinity>(), 1e-9);
    // The dense multipliers y of E w = e: H w + g + E'y = 0. In the QP's
    // convention the dynamics rows x_{k+1} - ... carry -pi_{k+1}... check
    // the stationarity with the Riccati multipliers instead (sign-free):
    // y_k = -pi_k (x_0 row: -pi_0).
    for (int k = 0; k <= kN; ++k) {
      EXPECT_LT((qp.pi(k) + sol.segment(kNv + k * kNx, kNx)).template lpNorm<Eigen::Infinity>(), 1e-8)
          << "stage " << k;
    }
  }
}

// The KKT conditions of min 1/2 w'Hw + g'w, E w = e, lo <= G w <= hi (soft
// rows: lo - s <= G w <= hi + s, s >= 0, cost l1 s + 1/2 l2 s^2), checked on
// the dense data with the QP's multipliers.
template <class Qp>
void ExpectKkt(Qp& qp, const Dense& d, double tol) {
  const Eigen::VectorXd w = Primal(qp);
  Eigen::VectorXd mult((kN + 1) * kNg);  // lam_lo - lam_hi
  for (int k = 0; k <= kN; ++k) {
    mult.segment(k * kNg, kNg) = qp.multipliers(k).col(0) - qp.multipliers(k).col(1);
  }
  // Equality multipliers from the Riccati pi (E rows: x_0 = xbar, dynamics).
  Eigen::VectorXd y(kNe);
  for (int k = 0; k <= kN; ++k) y.segment(k * kNx, kNx) = -qp.pi(k);
  const Eigen::VectorXd stat = d.H * w + d.g + d.E.transpose() * y - d.G.transpose() * mult;
  EXPECT_LT(stat.template lpNorm<Eigen::Infinity>(), tol) << "stationarity";
  EXPECT_LT((d.E * w - d.e).template lpNorm<Eigen::Infinity>(), tol) << "equalities";
  const Eigen::VectorXd gw = d.G * w;
  for (int k = 0; k <= kN; ++k) {
    const typename Qp::Stage& st = qp.stage(k);
    for (int i = 0; i < kNg; ++i) {
      const int row = k * kNg + i;
      const double ll = qp.multipliers(k)(i, 0), lh = qp.multipliers(k)(i, 1);
      EXPECT_GE(ll, -tol);
      EXPECT_GE(lh, -tol);
      const double below = st.lo[i] - gw[row], above = gw[row] - st.hi[i];
      if (!st.soft[i]) {
        EXPECT_LE(below, tol) << "row " << row;
        EXPECT_LE(above, tol) << "row " << row;
        if (std::isfinite(st.lo[i])) EXPECT_LT(std::abs(ll * below), tol) << "row " << row;
        if (std::isfinite(st.hi[i])) EXPECT_LT(std::abs(lh * above), tol) << "row " << row;
      } else {
        // A violated soft side: its multiplier is the penalty's slope
        // l1 + l2 s; a satisfied one: 0 <= lam <= l1, lam (margin) = 0.
        for (int side = 0; side < 2; ++side) {
          const double v = side == 0 ? below : above;
          const double lam = side == 0 ? ll : lh;
          if (!std::isfinite(side == 0 ? st.lo[i] : st.hi[i])) continue;
          if (v > 1e-7) {
            EXPECT_NEAR(lam, st.l1[i] + st.l2[i] * v, 1e-6) << "row " << row;
          } else {
            EXPECT_LE(lam, st.l1[i] + 1e-7) << "row " << row;
            EXPECT_LT(std::abs(lam * v), tol) << "row " << row;
          }
        }
      }
    }
  }
}

TYPED_TEST(RiccatiQpTest, BoundsAndGeneralRowsSatisfyKkt) {
  using Qp = TypeParam;
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  int active = 0;
  for (int trial = 0; trial < 10; ++trial) {
    Qp qp(kN);
    RandomProblem(&qp, &rng);
    // Feasible by construction (w = 0 meets every row), the random
    // gradients push against the rows.
    qp.initial_state().setZero();
    for (int k = 0; k <= kN; ++k) {
      typename Qp::Stage& st = qp.stage(k);
      st.b.setZero();
      st.q *= 3.0;
      st.r *= 3.0;
      // Rows 0, 1: input bounds; row 2: a state bound; row 3: a general row.
      if (k < kN) {
        st.D(0, 0) = 1.0;
        st.D(1, 1) = 1.0;
        st.lo[0] = -0.3;
        st.hi[0] = 0.3;
        st.hi[1] = 0.2;
        st.D(3, 0) = n(rng);
        st.D(3, 1) = n(rng);
      }
      if (k > 0) {
        st.C(2, 1) = 1.0;
        st.lo[2] = -0.5;
        st.hi[2] = 0.5;
      }
      st.C(3, 0) = n(rng);
      st.C(3, 2) = n(rng);
      st.lo[3] = -1.0;
      st.hi[3] = 0.4;
    }
    const Dense d = Assemble(qp);
    const RiccatiQpInfo info = qp.Solve({});
    ASSERT_TRUE(info.converged) << info.message;
    EXPECT_LT(info.iterations, 30);
    ExpectKkt(qp, d, 1e-7);
    for (int k = 0; k < kN; ++k) active += std::abs(std::abs(qp.u(k)[0]) - 0.3) < 1e-6;
  }
  EXPECT_GT(active, 5);  // the bounds really bind
}

TYPED_TEST(RiccatiQpTest, SoftRowsAreExactPenalties) {
  using Qp = TypeParam;
  std::mt19937 rng(5);
  Qp qp(kN);
  RandomProblem(&qp, &rng);
  // An infeasible pair: u_0 >= 1 hard-wise impossible with u_0 <= -1 soft.
  for (int k = 0; k < kN; ++k) {
    typename Qp::Stage& st = qp.stage(k);
    st.D(0, 0) = 1.0;
    st.lo[0] = -2.0;
    st.hi[0] = 2.0;
    st.D(1, 0) = 1.0;
    st.lo[1] = 5.0;  // soft: pulls u_0 up towards 5 against the hard 2
    st.soft[1] = true;
    st.l1[1] = 0.5;
    st.l2[1] = 3.0;
  }
  const Dense d = Assemble(qp);
  const RiccatiQpInfo info = qp.Solve({});
  ASSERT_TRUE(info.converged) << info.message;
  ExpectKkt(qp, d, 1e-7);
  for (int k = 0; k < kN; ++k) EXPECT_LE(qp.u(k)[0], 2.0 + 1e-8);
}

TYPED_TEST(RiccatiQpTest, InfeasibleHardRowsReportNotConverged) {
  using Qp = TypeParam;
  std::mt19937 rng(7);
  Qp qp(kN);
  RandomProblem(&qp, &rng);
  typename Qp::Stage& st = qp.stage(2);
  st.D(0, 0) = 1.0;
  st.D(1, 0) = 1.0;
  st.hi[0] = -1.0;
  st.lo[1] = 1.0;  // u >= 1 and u <= -1
  RiccatiQpOptions o;
  o.max_iterations = 40;
  const RiccatiQpInfo info = qp.Solve(o);
  EXPECT_FALSE(info.converged);
  EXPECT_STRNE(info.message, "");
}

TYPED_TEST(RiccatiQpTest, FactorizeThenFeedbackEqualsFullSolve) {
  using Qp = TypeParam;
  std::mt19937 rng(9);
  Qp qp(kN);
  RandomProblem(&qp, &rng);
  const Eigen::Vector3d x0 = qp.initial_state();
  const Eigen::VectorXd sol = SolveDenseKkt(Assemble(qp));
  qp.initial_state().setZero();  // unknown at factorisation
  ASSERT_TRUE(qp.Factorize({}));
  typename Qp::VecU u0 = Qp::VecU::Zero(kNu);
  qp.FeedbackInput(x0, &u0);
  EXPECT_LT((u0 - sol.segment(Ui(0), kNu)).template lpNorm<Eigen::Infinity>(), 1e-9);
  qp.Expand(x0);
  EXPECT_LT((Primal(qp) - sol.head(kNv)).template lpNorm<Eigen::Infinity>(), 1e-9);
}

// An input without cost or effect (its rows and columns of R and S, its
// column of B and its gradient zero; no regularisation) makes Quu, and the
// condensed Hessian, singular. Each engine's factorisation then shifts the
// diagonal once and gives the solution of the dense KKT system of the same
// QP with that input given a cost of its own (which decouples it: u = 0).
TYPED_TEST(RiccatiQpTest, InputWithoutEffectIsFactorisedAfterAShift) {
  using Qp = TypeParam;
  std::mt19937 rng(21);
  Qp qp(kN), ref(kN);
  RandomProblem(&qp, &rng);
  for (int k = 0; k < kN; ++k) {
    typename Qp::Stage& st = qp.stage(k);
    st.R.row(1).setZero();
    st.R.col(1).setZero();
    st.S.row(1).setZero();
    st.B.col(1).setZero();
    st.r[1] = 0.0;
  }
  for (int k = 0; k <= kN; ++k) ref.stage(k) = qp.stage(k);
  for (int k = 0; k < kN; ++k) ref.stage(k).R(1, 1) = 1.0;
  ref.initial_state() = qp.initial_state();
  const Eigen::VectorXd sol = SolveDenseKkt(Assemble(ref));
  const auto x0 = qp.initial_state();
  ASSERT_TRUE(qp.Factorize({}));
  qp.Expand(x0);
  EXPECT_LT((Primal(qp) - sol.head(kNv)).template lpNorm<Eigen::Infinity>(), 1e-9);
  for (int k = 0; k < kN; ++k) EXPECT_EQ(qp.u(k)[1], 0.0) << k;
}

// With a regularisation (the typed tests use none), condensing adds it to
// the same Q and R as the Riccati recursion: the same solution and pi, with
// rows and in the real-time split.
TEST(RiccatiQpCondensing, RegularisedQpIsTheRecursionsQp) {
  std::mt19937 rng(13);
  RiccatiQpOptions o;
  o.regularization = 0.7;
  for (bool rows : {false, true}) {
    FixedQp a(kN);
    CondensedFixedQp b(kN);
    RandomProblem(&a, &rng);
    for (int k = 0; k < kN && rows; ++k) {
      a.stage(k).D(0, 0) = 1.0;
      a.stage(k).lo[0] = -0.2;
      a.stage(k).hi[0] = 0.2;
    }
    for (int k = 0; k <= kN; ++k) b.stage(k) = a.stage(k);
    b.initial_state() = a.initial_state();
    const RiccatiQpInfo ia = a.Solve(o), ib = b.Solve(o);
    ASSERT_TRUE(ia.converged && ib.converged);
    if (!rows) {
      Dense d = Assemble(a);
      d.H.diagonal().array() += o.regularization;
      const Eigen::VectorXd sol = SolveDenseKkt(d);
      EXPECT_LT((Primal(a) - sol.head(kNv)).lpNorm<Eigen::Infinity>(), 1e-9) << "recursion";
      EXPECT_LT((Primal(b) - sol.head(kNv)).lpNorm<Eigen::Infinity>(), 1e-9) << "condensed";
    }
    for (int k = 0; k <= kN; ++k) {
      EXPECT_LT((a.x(k) - b.x(k)).lpNorm<Eigen::Infinity>(), 1e-7) << k;
      EXPECT_LT((a.pi(k) - b.pi(k)).lpNorm<Eigen::Infinity>(), 1e-6) << k;
      if (k < kN) EXPECT_LT((a.u(k) - b.u(k)).lpNorm<Eigen::Infinity>(), 1e-7) << k;
    }
    if (rows) continue;
    const Eigen::Vector3d x0 = a.initial_state();
    ASSERT_TRUE(a.Factorize(o) && b.Factorize(o));
    a.Expand(x0);
    b.Expand(x0);
    for (int k = 0; k <= kN; ++k) {
      EXPECT_LT((a.x(k) - b.x(k)).lpNorm<Eigen::Infinity>(), 1e-9) << k;
      EXPECT_LT((a.pi(k) - b.pi(k)).lpNorm<Eigen::Infinity>(), 1e-8) << k;
    }
  }
}

// The fixed-size engine's Cholesky (FixedLlt) against Eigen's LLT: the factor's
// solves with a matrix and a vector right-hand side on random positive
// definite matrices given by their lower triangle only (the upper one
// garbage, as Eigen's LLT ignores it); a pivot that is not positive
// reported (indefinite, and not a number, which Eigen's LLT would let
// through); and the same object factorising again after a failure, as the
// engine's retry with a shifted diagonal does.
template <int N>
void CheckFixedLlt(std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  using Mat = Eigen::Matrix<double, N, N>;
  for (int trial = 0; trial < 20; ++trial) {
    Mat m = Mat::NullaryExpr([&](Eigen::Index, Eigen::Index) { return u(*rng); });
    const Mat a = m * m.transpose() + 0.1 * Mat::Identity();
    Eigen::Matrix<double, N, 3> b = Eigen::Matrix<double, N, 3>::NullaryExpr(
        [&](Eigen::Index, Eigen::Index) { return u(*rng); });
    const Eigen::Matrix<double, N, 3> ref = a.llt().solve(b);
    Mat lower = a;
    for (int j = 1; j < N; ++j) {
      for (int i = 0; i < j; ++i) lower(i, j) = 10.0 * u(*rng);
    }
    internal::FixedLlt<N> chol;
    chol.compute(lower);
    ASSERT_EQ(chol.info(), Eigen::Success);
    Eigen::Matrix<double, N, 1> v = b.col(1);
    chol.solveInPlace(b);
    chol.solveInPlace(v);
    EXPECT_LT((b - ref).norm(), 1e-12 * (1.0 + ref.norm())) << N;
    EXPECT_LT((v - ref.col(1)).norm(), 1e-12 * (1.0 + ref.norm())) << N;
  }
  internal::FixedLlt<N> chol;
  Mat indefinite = Mat::Identity();
  indefinite(N - 1, N - 1) = -1e-3;
  chol.compute(indefinite);
  EXPECT_EQ(chol.info(), Eigen::NumericalIssue) << N;
  Mat nan = Mat::Identity();
  nan(0, 0) = std::numeric_limits<double>::quiet_NaN();
  chol.compute(nan);
  EXPECT_EQ(chol.info(), Eigen::NumericalIssue) << N;
  indefinite(N - 1, N - 1) = 2.0;
  chol.compute(indefinite);
  ASSERT_EQ(chol.info(), Eigen::Success) << N;
  Eigen::Matrix<double, N, 1> e = Eigen::Matrix<double, N, 1>::Ones();
  chol.solveInPlace(e);
  EXPECT_NEAR(e[N - 1], 0.5, 1e-15) << N;
  for (int i = 0; i + 1 < N; ++i) EXPECT_EQ(e[i], 1.0) << N;
}

TEST(RiccatiQpFixedLlt, SolvesAsEigensLltAndReportsBadPivots) {
  std::mt19937 rng(5);
  CheckFixedLlt<1>(&rng);
  CheckFixedLlt<2>(&rng);
  CheckFixedLlt<3>(&rng);
  CheckFixedLlt<4>(&rng);
}

// The loops of small_products.h (the engine's and the SQP's matrix-vector
// products) against Eigen's products, for fixed and dynamic sizes, with
// alpha 1, -1 and 0.5, into a whole vector and into a segment of a longer
// one (whose other entries must stay as they were); SetAx overwrites
// whatever y held.
template <int M, int N>
void CheckSmallProducts(int m, int n, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto random = [&](auto* a) {
    for (Eigen::Index i = 0; i < a->size(); ++i) a->data()[i] = u(*rng);
  };
  Eigen::Matrix<double, M, N> A(m, n);
  Eigen::Matrix<double, N, 1> x(n);
  Eigen::Matrix<double, M, 1> xt(m), y0(m);
  random(&A);
  random(&x);
  random(&xt);
  random(&y0);
  for (const double alpha : {1.0, -1.0, 0.5}) {
    const Eigen::VectorXd ax = y0 + alpha * (A * x), atx = x + alpha * (A.transpose() * xt);
    Eigen::Matrix<double, M, 1> y = y0;
    internal::AddAx(alpha, A, x, y);
    EXPECT_LT((y - ax).template lpNorm<Eigen::Infinity>(), 1e-14) << m << "x" << n;
    Eigen::Matrix<double, N, 1> z = x;
    internal::AddAtx(alpha, A, xt, z);
    EXPECT_LT((z - atx).template lpNorm<Eigen::Infinity>(), 1e-14) << m << "x" << n;
    // Into segments of longer vectors: the entries around them untouched.
    Eigen::VectorXd longer = Eigen::VectorXd::Constant(m + 4, 7.0);
    longer.segment(2, m) = y0;
    internal::AddAx(alpha, A, x, longer.segment(2, m));
    EXPECT_LT((longer.segment(2, m) - ax).template lpNorm<Eigen::Infinity>(), 1e-14);
    EXPECT_TRUE((longer.head(2).array() == 7.0).all() && (longer.tail(2).array() == 7.0).all());
    Eigen::VectorXd longer_t = Eigen::VectorXd::Constant(n + 4, 7.0);
    longer_t.segment(2, n) = x;
    internal::AddAtx(alpha, A, xt, longer_t.segment(2, n));
    EXPECT_LT((longer_t.segment(2, n) - atx).template lpNorm<Eigen::Infinity>(), 1e-14);
    EXPECT_TRUE((longer_t.head(2).array() == 7.0).all() &&
                (longer_t.tail(2).array() == 7.0).all());
  }
  Eigen::Matrix<double, M, 1> y = Eigen::Matrix<double, M, 1>::Constant(m, 1e300);
  internal::SetAx(A, x, y);
  EXPECT_LT((y - A * x).template lpNorm<Eigen::Infinity>(), 1e-14) << m << "x" << n;
  Eigen::VectorXd longer = Eigen::VectorXd::Constant(m + 4, 7.0);
  internal::SetAx(A, x, longer.segment(2, m));
  EXPECT_LT((longer.segment(2, m) - A * x).template lpNorm<Eigen::Infinity>(), 1e-14);
  EXPECT_TRUE((longer.head(2).array() == 7.0).all() && (longer.tail(2).array() == 7.0).all());
}

TEST(SmallProducts, MatchEigensProducts) {
  std::mt19937 rng(11);
  CheckSmallProducts<1, 1>(1, 1, &rng);
  CheckSmallProducts<3, 2>(3, 2, &rng);
  CheckSmallProducts<2, 6>(2, 6, &rng);
  CheckSmallProducts<8, 6>(8, 6, &rng);
  CheckSmallProducts<14, 7>(14, 7, &rng);
  CheckSmallProducts<Eigen::Dynamic, Eigen::Dynamic>(5, 4, &rng);
  CheckSmallProducts<Eigen::Dynamic, Eigen::Dynamic>(0, 3, &rng);
}

// A condensed engine solved with rows, then without: the second solve's
// costates are the dense KKT system's (no multiplier of the first is
// carried over).
TEST(RiccatiQpCondensing, RowsThenNoRows) {
  std::mt19937 rng(17);
  CondensedDynamicQp qp(kN);
  RandomProblem(&qp, &rng);
  for (int k = 0; k < kN; ++k) {
    qp.stage(k).D(0, 0) = 1.0;
    qp.stage(k).lo[0] = -0.05;
    qp.stage(k).hi[0] = 0.05;
  }
  ASSERT_TRUE(qp.Solve({}).converged);
  for (int k = 0; k < kN; ++k) {
    qp.stage(k).lo[0] = -INFINITY;
    qp.stage(k).hi[0] = INFINITY;
  }
  const Eigen::VectorXd sol = SolveDenseKkt(Assemble(qp));
  ASSERT_TRUE(qp.Solve({}).converged);
  EXPECT_LT((Primal(qp) - sol.head(kNv)).lpNorm<Eigen::Infinity>(), 1e-9);
  for (int k = 0; k <= kN; ++k) {
    EXPECT_LT((qp.pi(k) + sol.segment(kNv + k * kNx, kNx)).lpNorm<Eigen::Infinity>(), 1e-8) << k;
    EXPECT_EQ(qp.multipliers(k).lpNorm<Eigen::Infinity>(), 0.0) << k;
  }
}

}  // namespace
}  // namespace nmpc

namespace nmpc {
namespace {

// The input-box method against the interior point (whose KKT conditions
// the test above checks) on the same QPs.
TYPED_TEST(RiccatiQpTest, InputBoxProjectedNewtonEqualsInteriorPoint) {
  using Qp = TypeParam;
  std::mt19937 rng(21);
  int held = 0, iterations = 0, factorizations = 0;
  for (int trial = 0; trial < 10; ++trial) {
    Qp ipm(kN), box(kN);
    RandomProblem(&ipm, &rng);
    for (int k = 0; k < kN; ++k) {
      typename Qp::Stage& st = ipm.stage(k);
      st.q *= 3.0;
      st.r *= 3.0;
      st.D(0, 0) = 1.0;
      st.D(1, 1) = 1.0;
      st.lo.template head<2>() << -0.4, -0.3;
      st.hi.template head<2>() << 0.5, 0.2;
    }
    for (int k = 0; k <= kN; ++k) box.stage(k) = ipm.stage(k);
    box.initial_state() = ipm.initial_state();
    for (int k = 0; k < kN; ++k) {
      box.box_lo(k) = ipm.stage(k).lo.template head<2>();
      box.box_hi(k) = ipm.stage(k).hi.template head<2>();
    }
    RiccatiQpOptions o;
    o.tolerance = 1e-11;
    o.complementarity = 1e-13;
    const RiccatiQpInfo a = ipm.Solve(o);
    const RiccatiQpInfo b = box.SolveInputBox({}, false);
    ASSERT_TRUE(a.converged) << a.message;
    ASSERT_TRUE(b.converged) << b.message;
    EXPECT_LE(b.iterations, 10);
    if (!box.condensing()) {
      EXPECT_GE(b.factorizations, 1);
      EXPECT_LE(b.factorizations, b.iterations);
      iterations += b.iterations;
      factorizations += b.factorizations;
    }
    for (int k = 0; k <= kN; ++k) {
      EXPECT_LT((ipm.x(k) - box.x(k)).template lpNorm<Eigen::Infinity>(), 1e-7) << "trial " << trial;
      EXPECT_LT((ipm.pi(k) - box.pi(k)).template lpNorm<Eigen::Infinity>(), 1e-6) << "trial " << trial;
      if (k == kN) continue;
      EXPECT_LT((ipm.u(k) - box.u(k)).template lpNorm<Eigen::Infinity>(), 1e-7) << "trial " << trial;
      EXPECT_LT((ipm.multipliers(k).template topRows<2>() - box.box_multipliers(k)).template lpNorm<Eigen::Infinity>(),
                1e-6);
      for (int i = 0; i < 2; ++i) {
        held += box.u(k)[i] <= box.box_lo(k)[i] + 1e-12 || box.u(k)[i] >= box.box_hi(k)[i] - 1e-12;
      }
    }
  }
  EXPECT_GT(held, 10);  // the bounds bind
  // The iteration that confirms a step keeps its held set and reuses the
  // factorisation (the recursion's engines).
  if (!Qp(kN).condensing()) EXPECT_LT(factorizations, iterations);
}

// The real-time iteration's split: PrepareInputBox's factorisation serves
// SolveInputBox's first iteration when the held set is the same, and the
// iterates are those of a solve without it, bit for bit; writing a stage
// after the preparation ends it (a stale factorisation would change the
// solution).
TYPED_TEST(RiccatiQpTest, PreparedInputBoxGivesTheSameSolution) {
  using Qp = TypeParam;
  std::mt19937 rng(33);
  int reused = 0, changes_mattered = 0;
  for (int trial = 0; trial < 6; ++trial) {
    Qp plain(kN), same(kN), moved(kN), changed(kN), changed_plain(kN);
    RandomProblem(&plain, &rng);
    for (int k = 0; k < kN; ++k) {
      plain.stage(k).q *= 3.0;
      plain.stage(k).r *= 3.0;
    }
    for (Qp* q : {&same, &moved, &changed, &changed_plain}) {
      for (int k = 0; k <= kN; ++k) q->stage(k) = plain.stage(k);
    }
    const Eigen::VectorXd x0 = plain.initial_state();
    for (Qp* q : {&plain, &same, &moved, &changed, &changed_plain}) {
      for (int k = 0; k < kN; ++k) {
        q->box_lo(k) << -0.4, -0.3;
        q->box_hi(k) << 0.5, 0.2;
      }
      q->initial_state() = x0;
    }
    same.PrepareInputBox({});
    moved.initial_state().setZero();
    moved.PrepareInputBox({});
    moved.initial_state() = x0;
    changed.PrepareInputBox({});
    for (Qp* q : {&changed, &changed_plain}) q->stage(1).Q(0, 0) += 2.0;

    const RiccatiQpInfo a = plain.SolveInputBox({}, false);
    const RiccatiQpInfo b = same.SolveInputBox({}, false);
    const RiccatiQpInfo c = moved.SolveInputBox({}, false);
    const RiccatiQpInfo d = changed.SolveInputBox({}, false);
    const RiccatiQpInfo e = changed_plain.SolveInputBox({}, false);
    for (const RiccatiQpInfo* i : {&a, &b, &c, &d, &e}) ASSERT_TRUE(i->converged) << i->message;
    EXPECT_EQ(b.iterations, a.iterations);
    EXPECT_EQ(c.iterations, a.iterations);
    EXPECT_EQ(d.iterations, e.iterations);
    EXPECT_EQ(d.factorizations, e.factorizations);
    if (plain.condensing()) {
      EXPECT_EQ(b.factorizations, 0);
    } else {
      EXPECT_EQ(b.factorizations, a.factorizations - 1);
      EXPECT_LE(c.factorizations, a.factorizations);
      reused += c.factorizations < a.factorizations;
    }
    for (int k = 0; k <= kN; ++k) {
      EXPECT_EQ(same.x(k), plain.x(k)) << "trial " << trial << " k " << k;
      EXPECT_EQ(moved.x(k), plain.x(k)) << "trial " << trial << " k " << k;
      EXPECT_EQ(changed.x(k), changed_plain.x(k)) << "trial " << trial << " k " << k;
      if (k == kN) continue;
      EXPECT_EQ(same.u(k), plain.u(k)) << "trial " << trial << " k " << k;
      EXPECT_EQ(moved.u(k), plain.u(k)) << "trial " << trial << " k " << k;
      EXPECT_EQ(changed.u(k), changed_plain.u(k)) << "trial " << trial << " k " << k;
    }
    // The change matters where an input is free: the solution moved.
    double moved_by = 0.0;
    for (int k = 0; k < kN; ++k) moved_by += (changed.u(k) - plain.u(k)).norm();
    changes_mattered += moved_by > 1e-6;
  }
  EXPECT_GE(changes_mattered, 3);
  // Prepared with one regularisation, solved with another: not reused.
  {
    Qp prepared(kN), fresh(kN);
    RandomProblem(&prepared, &rng);
    for (int k = 0; k <= kN; ++k) fresh.stage(k) = prepared.stage(k);
    fresh.initial_state() = prepared.initial_state();
    for (Qp* q : {&prepared, &fresh}) {
      for (int k = 0; k < kN; ++k) {
        q->box_lo(k) << -0.4, -0.3;
        q->box_hi(k) << 0.5, 0.2;
      }
    }
    RiccatiQpOptions o;
    o.regularization = 1e-3;
    prepared.PrepareInputBox({});
    const RiccatiQpInfo p = prepared.SolveInputBox(o, false);
    const RiccatiQpInfo f = fresh.SolveInputBox(o, false);
    ASSERT_TRUE(p.converged && f.converged);
    EXPECT_EQ(p.factorizations, f.factorizations);
    for (int k = 0; k < kN; ++k) EXPECT_EQ(prepared.u(k), fresh.u(k)) << k;
  }
  if (!Qp(kN).condensing()) EXPECT_GT(reused, 0);  // the held set at x0 = 0 often is x0's
}

// A box that never binds: projected Newton takes the LQ step, then
// confirms it with the same (empty) held set and the same factorisation;
// its solution is the LQ problem's (Solve without rows).
TYPED_TEST(RiccatiQpTest, InputBoxThatNeverBindsFactorisesOnce) {
  using Qp = TypeParam;
  std::mt19937 rng(5);
  Qp lq(kN), box(kN);
  RandomProblem(&lq, &rng);
  for (int k = 0; k <= kN; ++k) {
    lq.stage(k).lo.setConstant(-INFINITY);
    lq.stage(k).hi.setConstant(INFINITY);
    box.stage(k) = lq.stage(k);
  }
  box.initial_state() = lq.initial_state();
  for (int k = 0; k < kN; ++k) {
    box.box_lo(k).setConstant(-1e3);
    box.box_hi(k).setConstant(1e3);
  }
  const RiccatiQpInfo a = lq.Solve({});
  const RiccatiQpInfo b = box.SolveInputBox({}, false);
  ASSERT_TRUE(a.converged) << a.message;
  ASSERT_TRUE(b.converged) << b.message;
  EXPECT_EQ(b.iterations, 2);
  EXPECT_EQ(b.factorizations, box.condensing() ? 0 : 1);
  for (int k = 0; k <= kN; ++k) {
    EXPECT_LT((lq.x(k) - box.x(k)).template lpNorm<Eigen::Infinity>(), 1e-9) << k;
    if (k < kN) EXPECT_LT((lq.u(k) - box.u(k)).template lpNorm<Eigen::Infinity>(), 1e-9) << k;
  }
}

}  // namespace
}  // namespace nmpc
