// The stage-structured QP of a multiple-shooting SQP step, solved by a
// Riccati recursion (work linear in the horizon N):
//
//   minimise  sum_{k<N} 1/2 [x;u]' [Q S'; S R] [x;u] + q'x + r'u  + 1/2 x_N'Q_N x_N + q_N'x_N
//   s.t.      x_0 = xbar_0,   x_{k+1} = A_k x_k + B_k u_k + b_k
//             lo_k <= C_k x_k + D_k u_k <= hi_k   (rows, either side may be infinite)
//             soft rows: lo - s_lo <= g <= hi + s_hi, s >= 0, cost l1 s + 1/2 l2 s^2
//
// Inequalities by a primal-dual interior point (Mehrotra predictor-corrector)
// in the Riccati structure, as HPIPM does: each side of a row has a slack
// t >= 0 and a multiplier lam >= 0 (soft rows also s >= 0 and its nu >= 0);
// eliminating them per row leaves an equality-constrained LQ problem with
// the Hessian Q + C' W C (W diagonal, per row) and a modified gradient, one
// backward Riccati factorisation per iteration, two vector passes
// (predictor, corrector). The LQ solve returns the dynamics multipliers pi
// directly (pi_{k+1} = P_{k+1} x_{k+1} + p_{k+1}, the value function's
// gradient). Without inequality rows the QP is one LQ solve.
//
// Why an interior point and not an active set: its iteration count hardly
// depends on how many bounds are active, each iteration is one Riccati pass
// whatever the active set, and it needs no combinatorial book-keeping
// inside the recursion; it does not warm-start (an active set would).
//
// Sizes per stage: Nx states, Nu inputs, at most Ng rows. A problem with at
// most 8 states, 4 inputs and 16 rows a stage is solved on fixed-size Eigen
// matrices, compiled in the caller's translation unit; a larger one by the
// same code on dynamic sizes, compiled once in the library
// (src/ocp/riccati_qp.cc): the fixed-size templates of a large problem were
// most of its file's compile time (the Panda example: RiccatiQp<14, 7, 21>
// was about half of the template instantiation clang's -ftime-trace
// showed). Either way the buffers are sized by the constructor: no solve
// allocates.
#ifndef NMPC_OCP_RICCATI_QP_H_
#define NMPC_OCP_RICCATI_QP_H_

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>  // inverse() of small fixed matrices
#include <Eigen/StdVector>

#include "nmpc/common/small_cholesky.h"
#include "nmpc/common/small_products.h"
#include "nmpc/control/box_qp.h"

namespace nmpc {

struct RiccatiQpOptions {
  int max_iterations = 50;         // interior-point iterations
  double tolerance = 1e-9;         // on stationarity, equalities and inequalities
  double complementarity = 1e-10;  // on the mean complementarity mu
  double fraction_to_boundary = 0.995;
  // Added to the diagonal of each stage's Hessian (keeps R + B'PB positive
  // when a residual does not depend on u); changes the steps, never a
  // converged SQP's solution.
  double regularization = 0.0;

  bool IsValid(std::string* why) const {
    auto fail = [why](const char* m) {
      if (why) *why = m;
      return false;
    };
    if (max_iterations < 1) return fail("qp.max_iterations must be >= 1");
    if (!(tolerance > 0.0) || !(complementarity > 0.0)) return fail("qp tolerances must be > 0");
    if (!(fraction_to_boundary > 0.0 && fraction_to_boundary < 1.0)) {
      return fail("qp.fraction_to_boundary must be in (0, 1)");
    }
    if (!(regularization >= 0.0) || !std::isfinite(regularization)) {
      return fail("qp.regularization must be finite and >= 0");
    }
    return true;
  }
};

struct RiccatiQpInfo {
  bool converged = false;
  int iterations = 0;
  // Riccati factorisations (backward passes of the matrices) the solve ran:
  // one per interior-point iteration; in SolveInputBox one per new held
  // set, fewer than its iterations when a held set repeats. 0 when
  // condensing.
  int factorizations = 0;
  double stationarity = 0.0, equality = 0.0, inequality = 0.0, complementarity = 0.0;
  const char* message = "";
};

namespace internal {

// The one retry after a Cholesky that failed in rounding near a singular
// matrix (the recursion's Quu, the condensed H): its diagonal shifted by
// 1e-12 (1 + the largest |diagonal entry|).
template <class Mat>
void ShiftDiagonalForRounding(Mat* m) {
  m->diagonal().array() += 1e-12 * (1.0 + m->diagonal().cwiseAbs().maxCoeff());
}

class DenseCondensing;
struct DenseCondensingDeleter {
  void operator()(DenseCondensing* d) const;
};

// The fixed-size engine factorises Quu by SmallCholesky (common/
// small_cholesky.h: Eigen's LLT would instantiate its blocked code in
// every problem's file), through the parts of Eigen::LLT's interface the
// dynamic engine uses.
template <int N>
class FixedLlt {
 public:
  void compute(const Eigen::Matrix<double, N, N>& a) { ok_ = chol_.Factor(a); }
  Eigen::ComputationInfo info() const { return ok_ ? Eigen::Success : Eigen::NumericalIssue; }
  template <class Derived>
  void solveInPlace(Eigen::MatrixBase<Derived>& b) const {
    chol_.SolveInPlace(&b.derived());
  }

 private:
  SmallCholesky<N> chol_;
  bool ok_ = false;
};

// The Riccati QP on sizes that are fixed (Nx, Nu, Ng > 0) or all
// Eigen::Dynamic (then given to the constructor). RiccatiQp below chooses.
// The member functions are defined out of the class, not inline, so that
// the explicit instantiation declaration after the class keeps the
// dynamic engine's code out of the callers' translation units.
template <int Nx, int Nu, int Ng>
class RiccatiEngine {
 public:
  static_assert((Nx > 0 && Nu > 0 && Ng > 0) ||
                    (Nx == Eigen::Dynamic && Nu == Eigen::Dynamic && Ng == Eigen::Dynamic),
                "RiccatiEngine: sizes all fixed and positive, or all Eigen::Dynamic");
  static constexpr bool kDynamic = Nx == Eigen::Dynamic;
  using VecX = Eigen::Matrix<double, Nx, 1>;
  using VecU = Eigen::Matrix<double, Nu, 1>;
  using VecG = Eigen::Matrix<double, Ng, 1>;
  using MatXX = Eigen::Matrix<double, Nx, Nx>;
  using MatXU = Eigen::Matrix<double, Nx, Nu>;
  using MatUX = Eigen::Matrix<double, Nu, Nx>;
  using MatUU = Eigen::Matrix<double, Nu, Nu>;
  using MatGX = Eigen::Matrix<double, Ng, Nx>;
  using MatGU = Eigen::Matrix<double, Ng, Nu>;
  using MatXG = Eigen::Matrix<double, Nx, Ng>;
  using MatUG = Eigen::Matrix<double, Nu, Ng>;
  using SideG = Eigen::Matrix<double, Ng, 2>;  // column 0: lower side, 1: upper side
  using SideU = Eigen::Matrix<double, Nu, 2>;

  // The data of stage k (k = N: only Q, q, C, lo, hi and the soft fields
  // are read; its u is absent). The constructor sizes and zeroes it, the
  // bounds infinite, no row soft.
  struct Stage {
    MatXX A;
    MatXU B;
    VecX b;
    MatXX Q;  // symmetric (without rows only its lower triangle is read)
    MatUX S;
    MatUU R;  // symmetric
    VecX q;
    VecU r;
    MatGX C;
    MatGU D;
    VecG lo, hi;
    Eigen::Matrix<bool, Ng, 1> soft;
    VecG l1, l2;
    // Sized (for dynamic sizes) and zeroed, the bounds infinite, no row soft.
    void Reset(int nx, int nu, int ng) {
      A.setZero(nx, nx);
      B.setZero(nx, nu);
      b.setZero(nx);
      Q.setZero(nx, nx);
      S.setZero(nu, nx);
      R.setZero(nu, nu);
      q.setZero(nx);
      r.setZero(nu);
      C.setZero(ng, nx);
      D.setZero(ng, nu);
      lo.setConstant(ng, -INFINITY);
      hi.setConstant(ng, INFINITY);
      soft.setConstant(ng, false);
      l1.setZero(ng);
      l2.setZero(ng);
    }
    EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  };

  RiccatiEngine(int horizon, int nx, int nu, int ng);

  int horizon() const { return n_; }
  // Writable access ends a factorisation PrepareInputBox kept (so do not
  // keep the reference across PrepareInputBox: write through a new one).
  Stage& stage(int k) {
    held_factorised_ = false;
    return stages_[k];
  }
  const Stage& stage(int k) const { return stages_[k]; }
  VecX& initial_state() { return xbar0_; }

  // Solution: x_k, u_k, the multipliers pi_k (k = 0: of x_0 = xbar_0;
  // k >= 1: of the dynamics of interval k-1), and per row the multipliers
  // of its lower and upper sides (>= 0) and slacks (soft rows).
  const VecX& x(int k) const { return x_[k]; }
  const VecU& u(int k) const { return u_[k]; }
  const VecX& pi(int k) const { return pi_[k]; }
  const SideG& multipliers(int k) const { return work_[k].lam; }
  const SideG& slacks(int k) const { return work_[k].s; }

  // The QP with its rows, by the interior point.
  RiccatiQpInfo Solve(const RiccatiQpOptions& o);

  // The QP with box bounds on the inputs only, box_lo(k) <= u_k <=
  // box_hi(k) (the stages' rows are ignored), by projected Newton on the
  // inputs (Bertsekas 1982), each Newton step one Riccati recursion with the
  // inputs held at a bound taken out: at the iterate U (states simulated
  // from xbar_0), the gradient of the reduced cost from the costates
  // (an adjoint pass), the held set (at a bound, gradient pointing out),
  // the LQ step on the rest, a projected backtracking search on the cost.
  // Converged when the free step vanishes (the KKT conditions). Warm: it
  // starts from the previous solve's inputs, projected. Each iteration is
  // one Riccati pass, or only its vector passes when the held set is the
  // one last factorised; the held set usually settles in a few.
  VecU& box_lo(int k) { return work_[k].box_lo; }
  VecU& box_hi(int k) { return work_[k].box_hi; }
  // Multipliers of the input box after SolveInputBox (columns: lower, upper).
  const SideU& box_multipliers(int k) const { return work_[k].box_lam; }
  RiccatiQpInfo SolveInputBox(const RiccatiQpOptions& o, bool warm);
  // The real-time iteration's preparation of SolveInputBox(o, false): the
  // held set of its first iteration at the present initial state, and
  // that set's factorisation, kept until a stage is written (stage(k)),
  // another solve or factorisation runs, or SolveInputBox uses it: when
  // the first held set there (at the measured initial state) and
  // o.regularization are the same, its first iteration only runs the
  // vector passes. The same iterates either way (a factorisation depends
  // on the stages' matrices, the regularisation and the held set only);
  // nothing kept when condensing.
  void PrepareInputBox(const RiccatiQpOptions& o);

  // Condensing (call once, at set-up; it allocates): from then on Solve,
  // SolveInputBox, Factorize and Expand eliminate the states, x_k = c_k +
  // G_k (u_0 .. u_{k-1}), and solve the dense QP in the N Nu inputs
  // (DenseCondensing below, compiled once in the library), then recover
  // the states, the costates pi and the rows' multipliers: the same
  // solution, with work cubic in the horizon instead of linear, and no
  // state in the factorised system (short horizons).
  void EnableCondensing();
  bool condensing() const { return dense_ != nullptr; }

  // The LQ split of the real-time iteration (no inequality rows): Factorize()
  // before x_0 is known (P_k, K_k, and the feedforward k_k), then
  // FeedbackInput(xbar0, &u0): u_0 = K_0 xbar0 + k_0 (without condensing
  // the value Expand gives u_0, to the bit), and Expand(xbar0) the whole
  // solution. False when R + B'PB is not positive definite. Expand reads
  // the stages' A, B and b: write no stage between the two.
  bool Factorize(const RiccatiQpOptions& o);
  template <class Derived, class U0>
  void FeedbackInput(const Eigen::MatrixBase<Derived>& xbar0, U0* u0) const {
    *u0 = work_[0].kff;
    AddAx(1.0, work_[0].K, xbar0, *u0);
  }
  template <class Derived>
  void Expand(const Eigen::MatrixBase<Derived>& xbar0) {
    xbar0_ = xbar0;
    xbar0_work_ = xbar0;
    if (dense_) {
      ExpandDense();
      return;
    }
    ForwardPass(false);
  }

 private:
  // Where the factorisation's gradients come from: the stages' data (an LQ
  // problem), the interior point's eliminated terms at the iterate, or as
  // they are (the input-box method's, set by SimulateAndGradient), with the
  // held inputs taken out.
  enum class Mode { kData, kBarrier, kHeldInputs };
  // Eigen's closed-form inverse of Quu: for at most 4 fixed inputs.
  static constexpr bool kSmallInverse = !kDynamic && Nu <= 4;

  struct Work {
    // Barrier-modified Hessian and gradient, dynamics residual.
    MatXX Qt;
    MatUX St;
    MatUU Rt;
    VecX qt, be;
    VecU rt;
    // Riccati: value function P, p; gain K, feedforward kff.
    MatXX P;
    VecX p;
    MatUX K;
    VecU kff;
    std::conditional_t<kDynamic, Eigen::LLT<MatUU>, FixedLlt<Nu>> llt;
    MatUU Quu_inv;
    bool use_inverse = false;
    // Interior-point quantities per row and side.
    Eigen::Matrix<bool, Ng, 2> has;
    SideG t, lam, s, nu;          // slack, multiplier, soft slack, its multiplier
    SideG dt, dlam, ds, dnu;      // steps
    SideG dt_aff, dlam_aff, ds_aff, dnu_aff;
    SideG rc, rcs;                // complementarity targets' residuals
    SideG Wt, et, Z;              // eliminated weights and offsets
    VecX dx;
    VecU du;
    VecX pi_new;
    MatXU Bw;                     // B as the recursion uses it
    // Qt, St, Rt and Bw would equal the stage's Q, S, R and B (no barrier,
    // regularisation or held input): the recursion reads those instead.
    bool matrices_in_place = false;
    VecU free;                    // input box: 1 free, 0 held at a bound
    VecU box_lo, box_hi;          // input box
    SideU box_lam;                // its multipliers (lower, upper)
    VecU du_saved;                // the input box's iterate before a search
    VecU gu;                      // the input box: reduced gradient dcost/du_k
    EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  };
  // The intermediate results of the passes, sized once (a temporary of a
  // dynamic size would allocate).
  struct Scratch {
    VecG g, dg, gamma, wsum, mult;
    VecX v, qx, gx, e;
    VecU qu, ru, sx, gu;
    MatXX closed, Pc, SK;
    MatXU PB;
    MatUU Quu;
    MatUX Qux, RK;
    MatXG CtW;
    MatUG DtW;
    EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  };

  // Sizes: compile-time constants for fixed sizes.
  int nx() const { return kDynamic ? nx_ : Nx; }
  int nu() const { return kDynamic ? nu_ : Nu; }
  int ng() const { return kDynamic ? ng_ : Ng; }
  static double Sign(int side) { return side == 0 ? 1.0 : -1.0; }
  bool Present(int k, int i, int side) const {
    const Stage& st = stages_[k];
    return side == 0 ? std::isfinite(st.lo[i]) : std::isfinite(st.hi[i]);
  }
  // The side's margin at the iterate, y = sign (g - bound): g - lo for the
  // lower side, hi - g for the upper (>= 0 where the side holds).
  double Margin(int k, int i, int side, const VecG& g) const {
    const Stage& st = stages_[k];
    return side == 0 ? g[i] - st.lo[i] : st.hi[i] - g[i];
  }

  // Where the recursion reads stage k's data from: the stage itself where
  // its Work copy would hold the same values (Work::matrices_in_place for Q,
  // S, R and B; vectors_in_place_ for q, r and b), else that copy (Qt, St,
  // Rt, Bw, qt, rt, be).
  const MatXX& Qk(int k) const { return InPlace(k) ? stages_[k].Q : work_[k].Qt; }
  const MatUX& Sk(int k) const { return InPlace(k) ? stages_[k].S : work_[k].St; }
  const MatUU& Rk(int k) const { return InPlace(k) ? stages_[k].R : work_[k].Rt; }
  const MatXU& Bk(int k) const { return InPlace(k) ? stages_[k].B : work_[k].Bw; }
  const VecX& qk(int k) const { return vectors_in_place_ ? stages_[k].q : work_[k].qt; }
  const VecU& rk(int k) const { return vectors_in_place_ ? stages_[k].r : work_[k].rt; }
  const VecX& bk(int k) const { return vectors_in_place_ ? stages_[k].b : work_[k].be; }
  bool InPlace(int k) const { return work_[k].matrices_in_place; }

  double DataScale() const;
  void RowValues(int k, VecG* g) const;
  void RowProduct(int k, const VecX& x, const VecU& u, VecG* g) const;
  int Initialize();
  double Complementarity() const;
  double ComplementarityAfter(double a) const;
  void SetComplementarityTargets(double target, bool corrector);
  void SaveAffine();
  void EliminatedTerms(int k);
  void UpdateGradients();
  bool BuildAndFactorize(const RiccatiQpOptions& o, Mode mode);
  double SimulateAndGradient(bool with_gradient);
  void CostateGradient();
  // The input box's start (U projected, cold: zero) and its cost, with the
  // gradient.
  double StartInputBox(bool warm);
  // The held set at U and its gradient, the held inputs' gradient entries
  // taken out of the LQ step (zero defects and initial residual); true
  // when it is the set of the last call.
  bool UpdateHeldSet();
  void VectorPass();
  void ForwardPass(bool delta);
  void RecoverInequalitySteps();
  double MaxStep(double cap) const;
  void TakeStep(double a);
  void Residuals(RiccatiQpInfo* info) const;
  // Condensing: the stages (and box bounds, inputs) to the dense solver,
  // its solution back.
  void ToDense(bool box, bool inputs);
  void FromDense();
  void ExpandDense();
  static RiccatiQpInfo Failed(RiccatiQpInfo* info, const char* why) {
    info->converged = false;
    info->message = why;
    return *info;
  }

  int n_, nx_, nu_, ng_;
  std::vector<Stage, Eigen::aligned_allocator<Stage>> stages_;
  std::vector<Work, Eigen::aligned_allocator<Work>> work_;
  std::vector<VecX, Eigen::aligned_allocator<VecX>> x_, pi_;
  std::vector<VecU, Eigen::aligned_allocator<VecU>> u_;
  VecX xbar0_, xbar0_work_;
  // PrepareInputBox's: P, K of the held set in work_[k].free, with this
  // regularisation.
  bool held_factorised_ = false;
  double held_regularization_ = 0.0;
  // The last factorisation read the stages' q, r and b in place (data mode:
  // its Work copies would be the same values), and the passes after it read
  // them there too (Work::matrices_in_place: the same for Q, S, R and B, per
  // stage, where no regularisation, barrier or held input changes them; a
  // -0.0 on a diagonal then stays -0.0, where the copy plus 0.0 gave +0.0).
  bool vectors_in_place_ = false;
  // The passes' temporaries. Residuals() and RowValues() are const but write
  // here: one engine must not be read from two threads at once.
  mutable Scratch s_;
  std::unique_ptr<DenseCondensing, DenseCondensingDeleter> dense_;
};

// Compiled once, in the library (src/ocp/riccati_qp.cc).
extern template class RiccatiEngine<Eigen::Dynamic, Eigen::Dynamic, Eigen::Dynamic>;

// The condensed QP (RiccatiEngine::EnableCondensing): the stages' data in,
// the same solution out. With G_k = d x_k / d U (U = (u_0 .. u_{N-1}),
// lower block-triangular) and c_k the states at U = 0,
//   H = sum_k [G_k; E_k]' [Q S'; S R] [G_k; E_k] + G_N' Q_N G_N,
//   g = sum_k G_k'(Q c_k + q) + E_k'(S c_k + r) + G_N'(Q_N c_N + q_N),
// each row C x_k + D u_k becomes a dense row of U with offset C c_k. The
// dense QP with rows is the Riccati engine's on one stage (the inputs U, a
// dummy state, the rows' interior point); with an input box only, the
// projected-Newton BoxQp of control/box_qp.h; without rows, a Cholesky
// factorisation of H (Factorize: g and c_k affine in xbar_0, so that the
// feedback is a matrix-vector product). The costates come from the
// stationarity in x backwards, pi_N = Q_N x_N + q_N + C_N' mu_N, pi_k =
// Q x_k + S' u_k + q + C_k' mu_k + A_k' pi_{k+1} (mu = upper - lower side).
// Buffers are sized by the constructor; no solve allocates.
class DenseCondensing {
 public:
  using Engine = RiccatiEngine<Eigen::Dynamic, Eigen::Dynamic, Eigen::Dynamic>;
  using Stage = Engine::Stage;

  DenseCondensing(int horizon, int nx, int nu, int ng);

  Stage& stage(int k) { return stages_[k]; }
  Eigen::VectorXd& initial_state() { return xbar0_; }
  // The input box (u_0 .. u_{N-1} stacked), and the inputs a warm
  // SolveInputBox starts from.
  Eigen::VectorXd& box_lo() { return box_lo_; }
  Eigen::VectorXd& box_hi() { return box_hi_; }
  Eigen::VectorXd& inputs() { return U_; }

  RiccatiQpInfo Solve(const RiccatiQpOptions& o);
  RiccatiQpInfo SolveInputBox(const RiccatiQpOptions& o, bool warm);
  // Without rows: H factorised, u_0 = K xbar_0 + k; false when H is not
  // positive definite. Then Expand(xbar_0) gives the whole solution.
  bool Factorize(const RiccatiQpOptions& o);
  const Eigen::MatrixXd& feedback_gain() const { return K0_; }
  const Eigen::VectorXd& feedback_offset() const { return k0_; }
  void Expand();  // from initial_state()

  const Eigen::VectorXd& x(int k) const { return x_[k]; }
  Eigen::VectorXd::ConstSegmentReturnType u(int k) const { return U_.segment(k * nu_, nu_); }
  const Eigen::VectorXd& pi(int k) const { return pi_[k]; }
  const Eigen::MatrixXd& multipliers(int k) const { return lam_[k]; }
  const Eigen::MatrixXd& slacks(int k) const { return slack_[k]; }
  const Eigen::MatrixXd& box_multipliers(int k) const { return box_lam_[k]; }

 private:
  // c_k (from xbar_0, or from 0 with Phi_k = d x_k / d xbar_0 and F = d g /
  // d xbar_0 for the feedback), G_k, H and g; `regularization` on Q and R.
  void Condense(double regularization, bool feedback);
  void DenseRows();
  // x_k from U and c_k (+ Phi_k xbar_0 for the feedback), then pi.
  void Recover(bool feedback, bool rows);
  int Columns(int k) const { return (k < n_ ? k : n_) * nu_; }  // of G_k not zero

  int n_, nx_, nu_, ng_;
  double regularization_ = 0.0;
  std::vector<Stage, Eigen::aligned_allocator<Stage>> stages_;
  std::vector<Eigen::MatrixXd> G_, Phi_, lam_, slack_, box_lam_;
  std::vector<Eigen::VectorXd> c_, x_, pi_;
  Eigen::VectorXd xbar0_, g_, U_, U0_, start_, box_lo_, box_hi_, grad_, k0_;
  Eigen::VectorXd v_, vu_, mu_;
  Eigen::MatrixXd H_, F_, KU_, K0_, QG_, SG_, Qr_, QPhi_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  Engine qp_;  // one stage: the inputs U and the rows
  BoxQp box_;
};

}  // namespace internal

// The stage-structured QP of Nx states, Nu inputs and Ng rows a stage, on
// fixed sizes when they are small, else on the library's dynamic engine.
template <int Nx, int Nu, int Ng>
inline constexpr bool kRiccatiFixedSizes = Nx <= 8 && Nu <= 4 && Ng <= 16;

namespace internal {
// The engine RiccatiQp<Nx, Nu, Ng> runs on: the fixed sizes, or all dynamic.
template <int Nx, int Nu, int Ng, bool kFixed = kRiccatiFixedSizes<Nx, Nu, Ng>>
using RiccatiEngineFor =
    RiccatiEngine<kFixed ? Nx : Eigen::Dynamic, kFixed ? Nu : Eigen::Dynamic,
                  kFixed ? Ng : Eigen::Dynamic>;
}  // namespace internal

template <int Nx, int Nu, int Ng>
class RiccatiQp : public internal::RiccatiEngineFor<Nx, Nu, Ng> {
  using Base = internal::RiccatiEngineFor<Nx, Nu, Ng>;

 public:
  static_assert(Nx > 0 && Nu > 0 && Ng > 0, "RiccatiQp: sizes must be positive");
  explicit RiccatiQp(int horizon) : Base(horizon, Nx, Nu, Ng) {}
};

namespace internal {
template <int Nx, int Nu, int Ng>
RiccatiEngine<Nx, Nu, Ng>::RiccatiEngine(int horizon, int nx, int nu, int ng)
    : n_(horizon), nx_(nx), nu_(nu), ng_(ng) {
  if (!kDynamic && (nx != Nx || nu != Nu || ng != Ng)) {
    throw std::invalid_argument("RiccatiEngine: the sizes differ from the template's");
  }
  if (horizon < 1 || nx < 1 || nu < 1 || ng < 1) {
    throw std::invalid_argument("RiccatiEngine: horizon and sizes must be >= 1");
  }
  stages_.resize(n_ + 1);
  work_.resize(n_ + 1);
  for (Stage& st : stages_) st.Reset(nx, nu, ng);
  for (Work& w : work_) {
    w.Qt.setZero(nx, nx);
    w.St.setZero(nu, nx);
    w.Rt.setZero(nu, nu);
    w.qt.setZero(nx);
    w.be.setZero(nx);
    w.rt.setZero(nu);
    w.P.setZero(nx, nx);
    w.p.setZero(nx);
    w.K.setZero(nu, nx);
    w.kff.setZero(nu);
    w.llt.compute(MatUU::Identity(nu, nu));  // sizes it (and sets its info)
    w.Quu_inv.setZero(nu, nu);
    w.has.setConstant(ng, 2, false);
    for (SideG* m : {&w.t, &w.lam, &w.s, &w.nu, &w.dt, &w.dlam, &w.ds, &w.dnu, &w.dt_aff,
                     &w.dlam_aff, &w.ds_aff, &w.dnu_aff, &w.rc, &w.rcs, &w.Wt, &w.et, &w.Z}) {
      m->setZero(ng, 2);
    }
    w.dx.setZero(nx);
    w.du.setZero(nu);
    w.pi_new.setZero(nx);
    w.Bw.setZero(nx, nu);
    w.free.setOnes(nu);
    w.box_lo.setConstant(nu, -INFINITY);
    w.box_hi.setConstant(nu, INFINITY);
    w.box_lam.setZero(nu, 2);
    w.du_saved.setZero(nu);
    w.gu.setZero(nu);
  }
  x_.assign(n_ + 1, VecX::Zero(nx));
  u_.assign(n_ + 1, VecU::Zero(nu));
  pi_.assign(n_ + 1, VecX::Zero(nx));
  xbar0_.setZero(nx);
  xbar0_work_.setZero(nx);
  for (VecG* v : {&s_.g, &s_.dg, &s_.gamma, &s_.wsum, &s_.mult}) v->setZero(ng);
  for (VecX* v : {&s_.v, &s_.qx, &s_.gx, &s_.e}) v->setZero(nx);
  for (VecU* v : {&s_.qu, &s_.ru, &s_.sx, &s_.gu}) v->setZero(nu);
  for (MatXX* m : {&s_.closed, &s_.Pc, &s_.SK}) m->setZero(nx, nx);
  s_.PB.setZero(nx, nu);
  s_.Quu.setZero(nu, nu);
  s_.Qux.setZero(nu, nx);
  s_.RK.setZero(nu, nx);
  s_.CtW.setZero(nx, ng);
  s_.DtW.setZero(nu, ng);
}

template <int Nx, int Nu, int Ng>
RiccatiQpInfo RiccatiEngine<Nx, Nu, Ng>::Solve(const RiccatiQpOptions& o) {
  held_factorised_ = false;
  if (dense_) {
    ToDense(false, false);
    const RiccatiQpInfo info = dense_->Solve(o);
    FromDense();
    return info;
  }
  RiccatiQpInfo info;
  const int m = Initialize();
  if (m == 0) {
    // An equality-constrained LQ problem: one factorisation and solve.
    info.iterations = 1;
    if (!BuildAndFactorize(o, Mode::kData)) return Failed(&info, "Riccati factorisation failed");
    ++info.factorizations;
    VectorPass();
    ForwardPass(false);
    info.converged = true;  // exact (residuals: rounding; not computed)
    return info;
  }
  // Tolerances relative to the data's scale (a cost weighted by 1e4 has
  // gradients of that size), and a floor on the centring target: driving mu
  // far below its tolerance only makes the barrier weights lam / t
  // overflow the Riccati recursion.
  const double scale = DataScale();
  const double mu_floor = 0.1 * o.complementarity;
  for (int it = 0; it < o.max_iterations; ++it) {
    info.iterations = it + 1;
    const double mu = Complementarity() / m;
    if (it > 0) {
      Residuals(&info);
      info.complementarity = mu;
      if (info.stationarity <= o.tolerance * scale && info.equality <= o.tolerance * scale &&
          info.inequality <= o.tolerance * scale && mu <= o.complementarity) {
        info.converged = true;
        info.iterations = it;
        return info;
      }
    }
    if (!std::isfinite(mu)) return Failed(&info, "QP iterate is not finite");
    // Predictor (affine scaling, sigma = 0).
    SetComplementarityTargets(0.0, /*corrector=*/false);
    if (!BuildAndFactorize(o, Mode::kBarrier)) return Failed(&info, "Riccati factorisation failed");
    ++info.factorizations;
    VectorPass();
    ForwardPass(true);
    RecoverInequalitySteps();
    const double alpha_aff = MaxStep(1.0);
    const double mu_aff = ComplementarityAfter(alpha_aff) / m;
    const double sigma = std::pow(std::min(1.0, mu_aff / std::max(mu, 1e-300)), 3);
    // Corrector: centring plus the second-order term, same factorisation.
    SaveAffine();
    SetComplementarityTargets(std::max(sigma * mu, mu_floor), /*corrector=*/true);
    UpdateGradients();
    VectorPass();
    ForwardPass(true);
    RecoverInequalitySteps();
    const double alpha = std::min(1.0, o.fraction_to_boundary * MaxStep(1.0 / o.fraction_to_boundary));
    TakeStep(alpha);
  }
  Residuals(&info);
  info.complementarity = Complementarity() / m;
  info.message = "QP interior point reached its iteration cap (hard constraints infeasible?)";
  return info;
}

template <int Nx, int Nu, int Ng>
RiccatiQpInfo RiccatiEngine<Nx, Nu, Ng>::SolveInputBox(const RiccatiQpOptions& o, bool warm) {
  if (dense_) {
    ToDense(true, warm);
    const RiccatiQpInfo info = dense_->SolveInputBox(o, warm);
    FromDense();
    return info;
  }
  RiccatiQpInfo info;
  // The QP's data do not change within a solve: while the held set stays
  // the one last factorised (here or by PrepareInputBox), its recursion
  // (P, K) serves again and only the vector passes run (the usual last
  // iteration, which confirms the step).
  bool factorised = held_factorised_ && held_regularization_ == o.regularization;
  held_factorised_ = false;
  double cost = StartInputBox(warm);
  for (int it = 0; it < o.max_iterations; ++it) {
    info.iterations = it + 1;
    const bool same_held_set = UpdateHeldSet() && factorised;
    if (!same_held_set) {
      if (!BuildAndFactorize(o, Mode::kHeldInputs)) {
        return Failed(&info, "Riccati factorisation failed");
      }
      factorised = true;
      ++info.factorizations;
    }
    VectorPass();
    ForwardPass(true);
    double step = 0.0, scale = 1.0;
    for (int k = 0; k < n_; ++k) {
      step = std::max(step, work_[k].du.template lpNorm<Eigen::Infinity>());
      scale = std::max(scale, u_[k].template lpNorm<Eigen::Infinity>());
    }
    if (step <= 1e-13 * scale) {
      info.converged = true;
      break;
    }
    // Projected backtracking on the reduced cost.
    for (int k = 0; k < n_; ++k) work_[k].du_saved = u_[k];
    double alpha = 1.0, trial = cost;
    bool decreased = false;
    for (int ls = 0; ls < 30; ++ls, alpha *= 0.5) {
      for (int k = 0; k < n_; ++k) {
        const Work& w = work_[k];
        u_[k] = (w.du_saved + alpha * w.du).cwiseMax(w.box_lo).cwiseMin(w.box_hi);
      }
      trial = SimulateAndGradient(false);
      if (trial <= cost) {
        decreased = true;
        break;
      }
    }
    if (!decreased) {
      // Not a descent direction for the projected problem (a held set
      // that cycles): report it; the caller has the interior point.
      for (int k = 0; k < n_; ++k) u_[k] = work_[k].du_saved;
      SimulateAndGradient(true);
      break;
    }
    // The accepted trial was the last point simulated: only its adjoint
    // pass is missing.
    const double change = std::abs(cost - trial);
    cost = trial;
    CostateGradient();
    if (change <= 1e-15 * std::abs(cost)) {
      info.converged = true;
      break;
    }
  }
  // Multipliers: costates as pi, the box's from the reduced gradient.
  for (int k = 0; k < n_; ++k) {
    Work& w = work_[k];
    for (int i = 0; i < nu(); ++i) {
      w.box_lam(i, 0) = (u_[k][i] <= w.box_lo[i]) ? std::max(0.0, w.gu[i]) : 0.0;
      w.box_lam(i, 1) = (u_[k][i] >= w.box_hi[i]) ? std::max(0.0, -w.gu[i]) : 0.0;
    }
  }
  if (!info.converged) info.message = "input-box QP reached its iteration cap";
  return info;
}

template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::PrepareInputBox(const RiccatiQpOptions& o) {
  held_factorised_ = false;
  if (dense_) return;
  StartInputBox(false);
  UpdateHeldSet();
  held_factorised_ = BuildAndFactorize(o, Mode::kHeldInputs);
  held_regularization_ = o.regularization;
}

template <int Nx, int Nu, int Ng>
double RiccatiEngine<Nx, Nu, Ng>::StartInputBox(bool warm) {
  for (int k = 0; k < n_; ++k) {
    Work& w = work_[k];
    if (!warm) u_[k].setZero();
    u_[k] = u_[k].cwiseMax(w.box_lo).cwiseMin(w.box_hi);
    w.has.setConstant(false);
  }
  return SimulateAndGradient(true);
}

template <int Nx, int Nu, int Ng>
bool RiccatiEngine<Nx, Nu, Ng>::UpdateHeldSet() {
  bool same = true;
  for (int k = 0; k < n_; ++k) {
    Work& w = work_[k];
    for (int i = 0; i < nu(); ++i) {
      const bool at_lo = u_[k][i] <= w.box_lo[i] && w.gu[i] > 0.0;
      const bool at_hi = u_[k][i] >= w.box_hi[i] && w.gu[i] < 0.0;
      const double f = (at_lo || at_hi) ? 0.0 : 1.0;
      same = same && f == w.free[i];
      w.free[i] = f;
      w.rt[i] *= f;
    }
    w.be.setZero();
  }
  xbar0_work_.setZero();
  return same;
}

template <int Nx, int Nu, int Ng>
bool RiccatiEngine<Nx, Nu, Ng>::Factorize(const RiccatiQpOptions& o) {
  held_factorised_ = false;
  if (dense_) {
    ToDense(false, false);
    if (!dense_->Factorize(o)) return false;
    work_[0].K = dense_->feedback_gain();
    work_[0].kff = dense_->feedback_offset();
    return true;
  }
  Initialize();
  if (!BuildAndFactorize(o, Mode::kData)) return false;
  VectorPass();
  return true;
}

template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::EnableCondensing() {
  if (!dense_) dense_.reset(new DenseCondensing(n_, nx(), nu(), ng()));
}

template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::ToDense(bool box, bool inputs) {
  for (int k = 0; k <= n_; ++k) {
    const Stage& st = stages_[k];
    typename DenseCondensing::Stage& d = dense_->stage(k);
    d.A = st.A;
    d.B = st.B;
    d.b = st.b;
    d.Q = st.Q;
    d.S = st.S;
    d.R = st.R;
    d.q = st.q;
    d.r = st.r;
    d.C = st.C;
    d.D = st.D;
    d.lo = st.lo;
    d.hi = st.hi;
    d.soft = st.soft;
    d.l1 = st.l1;
    d.l2 = st.l2;
    if (k == n_) continue;
    if (box) {
      dense_->box_lo().segment(k * nu(), nu()) = work_[k].box_lo;
      dense_->box_hi().segment(k * nu(), nu()) = work_[k].box_hi;
    }
    if (inputs) dense_->inputs().segment(k * nu(), nu()) = u_[k];
  }
  dense_->initial_state() = xbar0_;
}

template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::FromDense() {
  for (int k = 0; k <= n_; ++k) {
    x_[k] = dense_->x(k);
    pi_[k] = dense_->pi(k);
    work_[k].lam = dense_->multipliers(k);
    work_[k].s = dense_->slacks(k);
    if (k == n_) continue;
    u_[k] = dense_->u(k);
    work_[k].box_lam = dense_->box_multipliers(k);
  }
}

template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::ExpandDense() {
  dense_->initial_state() = xbar0_;
  dense_->Expand();
  FromDense();
}

// max(1, the largest gradient, offset or finite bound entry).
template <int Nx, int Nu, int Ng>
double RiccatiEngine<Nx, Nu, Ng>::DataScale() const {
  double s = 1.0;
  for (int k = 0; k <= n_; ++k) {
    const Stage& st = stages_[k];
    s = std::max(s, st.q.template lpNorm<Eigen::Infinity>());
    if (k < n_) {
      s = std::max(s, st.r.template lpNorm<Eigen::Infinity>());
      s = std::max(s, st.b.template lpNorm<Eigen::Infinity>());
    }
    for (int i = 0; i < ng(); ++i) {
      if (std::isfinite(st.lo[i])) s = std::max(s, std::abs(st.lo[i]));
      if (std::isfinite(st.hi[i])) s = std::max(s, std::abs(st.hi[i]));
    }
  }
  return s;
}

// g = C x + D u at the current iterate (rows of stage k).
template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::RowValues(int k, VecG* g) const {
  RowProduct(k, x_[k], u_[k], g);
}

// g = C_k x + D_k u (u unused at the terminal stage k = N).
template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::RowProduct(int k, const VecX& x, const VecU& u, VecG* g) const {
  SetAx(stages_[k].C, x, *g);
  if (k < n_) AddAx(1.0, stages_[k].D, u, *g);
}

// Zero start, interior slacks and multipliers. Returns the number of
// present sides.
template <int Nx, int Nu, int Ng>
int RiccatiEngine<Nx, Nu, Ng>::Initialize() {
  int m = 0;
  for (int k = 0; k <= n_; ++k) {
    x_[k].setZero();
    u_[k].setZero();
    pi_[k].setZero();
    Work& w = work_[k];
    const Stage& st = stages_[k];
    if (!st.lo.array().isFinite().any() && !st.hi.array().isFinite().any()) {
      w.has.setConstant(false);  // no rows at this stage
      continue;
    }
    VecG& g = s_.g;
    RowValues(k, &g);
    for (int i = 0; i < ng(); ++i) {
      for (int side = 0; side < 2; ++side) {
        const bool has = Present(k, i, side);
        w.has(i, side) = has;
        w.t(i, side) = 1.0;
        w.lam(i, side) = 0.0;
        w.s(i, side) = 0.0;
        w.nu(i, side) = 0.0;
        if (!has) continue;
        ++m;
        const double y = Margin(k, i, side, g);
        w.lam(i, side) = 1.0;
        if (st.soft[i]) {
          // lam + nu = l1 at the start, so that the slack's stationarity
          // l1 + l2 s - lam - nu holds for a large l1 (else its residual
          // takes tens of iterations to remove).
          w.s(i, side) = 1.0 + std::max(0.0, -y);
          w.lam(i, side) = w.nu(i, side) = std::max(1.0, 0.5 * st.l1[i]);
          w.t(i, side) = y + w.s(i, side);
        } else {
          w.t(i, side) = std::max(y, 1.0);
        }
      }
    }
  }
  xbar0_work_ = xbar0_;
  return m;
}

template <int Nx, int Nu, int Ng>
double RiccatiEngine<Nx, Nu, Ng>::Complementarity() const {
  double c = 0.0;
  for (int k = 0; k <= n_; ++k) {
    const Work& w = work_[k];
    for (int i = 0; i < ng(); ++i) {
      for (int side = 0; side < 2; ++side) {
        if (!w.has(i, side)) continue;
        c += w.lam(i, side) * w.t(i, side);
        if (stages_[k].soft[i]) c += w.nu(i, side) * w.s(i, side);
      }
    }
  }
  return c;
}

template <int Nx, int Nu, int Ng>
double RiccatiEngine<Nx, Nu, Ng>::ComplementarityAfter(double a) const {
  double c = 0.0;
  for (int k = 0; k <= n_; ++k) {
    const Work& w = work_[k];
    for (int i = 0; i < ng(); ++i) {
      for (int side = 0; side < 2; ++side) {
        if (!w.has(i, side)) continue;
        c += (w.lam(i, side) + a * w.dlam(i, side)) * (w.t(i, side) + a * w.dt(i, side));
        if (stages_[k].soft[i]) {
          c += (w.nu(i, side) + a * w.dnu(i, side)) * (w.s(i, side) + a * w.ds(i, side));
        }
      }
    }
  }
  return c;
}

// rc = lam t - target (+ the affine second-order term in the corrector).
template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::SetComplementarityTargets(double target, bool corrector) {
  for (int k = 0; k <= n_; ++k) {
    Work& w = work_[k];
    w.rc = w.lam.cwiseProduct(w.t).array() - target;
    w.rcs = w.nu.cwiseProduct(w.s).array() - target;
    if (corrector) {
      w.rc += w.dlam_aff.cwiseProduct(w.dt_aff);
      w.rcs += w.dnu_aff.cwiseProduct(w.ds_aff);
    }
  }
}

template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::SaveAffine() {
  for (Work& w : work_) {
    w.dt_aff = w.dt;
    w.dlam_aff = w.dlam;
    w.ds_aff = w.ds;
    w.dnu_aff = w.dnu;
  }
}

// Per side: W = lam / t and, soft, Z = l2 + W + nu / s; the eliminated
// weight Wt = W (1 - W / Z) and offset et (see the header comment's
// elimination: dlam = -et - Wt c' d).
template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::EliminatedTerms(int k) {
  Work& w = work_[k];
  const Stage& st = stages_[k];
  VecG& g = s_.g;
  RowValues(k, &g);
  for (int i = 0; i < ng(); ++i) {
    for (int side = 0; side < 2; ++side) {
      w.Wt(i, side) = 0.0;
      w.et(i, side) = 0.0;
      if (!w.has(i, side)) continue;
      const double t = w.t(i, side), lam = w.lam(i, side);
      const double rp = Margin(k, i, side, g) + w.s(i, side) - t;
      const double W = lam / t;
      const double e = (w.rc(i, side) + lam * rp) / t;
      if (st.soft[i]) {
        const double s = w.s(i, side), nu = w.nu(i, side);
        const double rs = st.l1[i] + st.l2[i] * s - lam - nu;
        const double Z = st.l2[i] + W + nu / s;
        w.Z(i, side) = Z;
        w.Wt(i, side) = W * (1.0 - W / Z);
        w.et(i, side) = e - (W / Z) * (rs + e + w.rcs(i, side) / s);
      } else {
        w.Wt(i, side) = W;
        w.et(i, side) = e;
      }
    }
  }
}

// Gradient of the eliminated LQ problem at the iterate: H d + g + C'gamma.
template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::UpdateGradients() {
  for (int k = 0; k <= n_; ++k) {
    EliminatedTerms(k);
    Work& w = work_[k];
    const Stage& st = stages_[k];
    VecG& gamma = s_.gamma;
    gamma = -(w.lam.col(0) - w.et.col(0)) + (w.lam.col(1) - w.et.col(1));
    w.qt = st.q;
    AddAx(1.0, st.Q, x_[k], w.qt);
    AddAtx(1.0, st.C, gamma, w.qt);
    if (k < n_) {
      AddAtx(1.0, st.S, u_[k], w.qt);
      w.rt = st.r;
      AddAx(1.0, st.R, u_[k], w.rt);
      AddAx(1.0, st.S, x_[k], w.rt);
      AddAtx(1.0, st.D, gamma, w.rt);
      w.be = st.b - x_[k + 1];
      AddAx(1.0, st.A, x_[k], w.be);
      AddAx(1.0, st.B, u_[k], w.be);
    }
  }
  xbar0_work_ = xbar0_ - x_[0];
}

template <int Nx, int Nu, int Ng>
bool RiccatiEngine<Nx, Nu, Ng>::BuildAndFactorize(const RiccatiQpOptions& o, Mode mode) {
  // (Every caller has ended a prepared factorisation: held_factorised_.)
  const bool barrier = mode == Mode::kBarrier, masked = mode == Mode::kHeldInputs;
  vectors_in_place_ = mode == Mode::kData;
  if (barrier) {
    UpdateGradients();
  } else if (mode == Mode::kData) {
    xbar0_work_ = xbar0_;
  }
  Scratch& s = s_;
  for (int k = 0; k <= n_; ++k) {
    Work& w = work_[k];
    const Stage& st = stages_[k];
    w.matrices_in_place = !barrier && o.regularization == 0.0 &&
                          (!masked || k == n_ || (w.free.array() == 1.0).all());
    if (w.matrices_in_place) continue;
    w.Qt = st.Q;
    for (int i = 0; i < nx(); ++i) w.Qt(i, i) += o.regularization;
    if (k < n_) {
      w.St = st.S;
      w.Rt = st.R;
      w.Bw = st.B;
      for (int i = 0; i < nu(); ++i) w.Rt(i, i) += o.regularization;
      if (masked) {
        // Held inputs leave the LQ problem: identity rows of R, zero rows
        // of S, zero columns of B (free: 1 or 0; SolveInputBox zeroes
        // their gradient entries).
        for (int j = 0; j < nu(); ++j) {
          const double fj = w.free[j];
          for (int i = 0; i < nu(); ++i) w.Rt(i, j) *= w.free[i] * fj;
          w.Rt(j, j) += 1.0 - fj;
          for (int i = 0; i < nx(); ++i) {
            w.St(j, i) *= fj;
            w.Bw(i, j) *= fj;
          }
        }
      }
    }
    if (barrier && w.has.any()) {
      s.wsum = w.Wt.col(0) + w.Wt.col(1);
      s.CtW.noalias() = st.C.transpose() * s.wsum.asDiagonal();
      w.Qt.noalias() += s.CtW.lazyProduct(st.C);
      if (k < n_) {
        s.DtW.noalias() = st.D.transpose() * s.wsum.asDiagonal();
        w.St.noalias() += s.DtW.lazyProduct(st.C);
        w.Rt.noalias() += s.DtW.lazyProduct(st.D);
      }
    }
  }
  // Backward: P_N = Qt_N, and for k < N the gain K = -Quu^-1 Qux and
  //   P_k = Qt + A' P_{k+1} A + Qux' K            (= Qxx - K'Quu K)
  // without barrier weights, and with them
  //   P_k = Qt + K'Rt K + St'K + K'St + (A + B K)' P_{k+1} (A + B K),
  // the same matrix, which stays positive semidefinite in rounding when the
  // barrier weights of nearly active rows grow large (the short form loses
  // definiteness there and the next Cholesky fails). The short form has a
  // fifth fewer products (the paper's arm: 6 states, 2 inputs).
  work_[n_].P = Qk(n_);
  for (int k = n_ - 1; k >= 0; --k) {
    Work& w = work_[k];
    const Stage& st = stages_[k];
    const MatXX& Pn = work_[k + 1].P;
    const MatXU& B = Bk(k);  // B, or with held inputs' columns zero
    s.PB.noalias() = Pn * B;
    MatUU& Quu = s.Quu;
    Quu = Rk(k);
    Quu.noalias() += B.transpose() * s.PB;
    MatUX& Qux = s.Qux;
    Qux = Sk(k);
    if (barrier) {
      Qux.noalias() += s.PB.transpose() * st.A;
    } else {
      s.Pc.noalias() = Pn.lazyProduct(st.A);  // P_{k+1} A
      Qux.noalias() += B.transpose() * s.Pc;
    }
    w.llt.compute(Quu);
    if (w.llt.info() != Eigen::Success) {
      ShiftDiagonalForRounding(&Quu);  // rounding near a singular Quu: once
      w.llt.compute(Quu);
      if (w.llt.info() != Eigen::Success) return false;
    }
    w.use_inverse = kSmallInverse && !barrier;
    if constexpr (kSmallInverse) {
      // Eigen's closed-form inverse of a small fixed matrix (positive
      // definite: checked by the Cholesky above) beats a blocked
      // triangular solve with a matrix right-hand side; not with barrier
      // weights, whose conditioning needs the Cholesky solve (measured:
      // an interior point then stalls).
      if (w.use_inverse) {
        w.Quu_inv = Quu.inverse();
        w.K.noalias() = -(w.Quu_inv.lazyProduct(Qux));
      }
    }
    if (!w.use_inverse) {
      w.K = -Qux;
      w.llt.solveInPlace(w.K);
    }
    w.P = Qk(k);
    if (!barrier) {
      // The lower triangle of A'(P A) + Qux'K, mirrored (P symmetric).
      bool finite = true;
      for (int j = 0; j < nx(); ++j) {
        for (int i = j; i < nx(); ++i) {
          const double v = w.P(i, j) + st.A.col(i).dot(s.Pc.col(j)) + Qux.col(i).dot(w.K.col(j));
          w.P(i, j) = w.P(j, i) = v;
        }
        finite = finite && w.P.col(j).allFinite();
      }
      if (!finite) return false;
      continue;
    }
    s.closed = st.A;
    s.closed.noalias() += B * w.K;
    s.Pc.noalias() = Pn.lazyProduct(s.closed);
    s.RK.noalias() = w.Rt * w.K;
    s.SK.noalias() = w.St.transpose() * w.K;
    w.P.noalias() += w.K.transpose() * s.RK;
    w.P.noalias() += s.closed.transpose().lazyProduct(s.Pc);
    // + SK + SK', and symmetrised: P = (P + P') / 2.
    bool finite = true;
    for (int j = 0; j < nx(); ++j) {
      for (int i = 0; i < j; ++i) {
        const double v = 0.5 * (w.P(i, j) + w.P(j, i)) + (s.SK(i, j) + s.SK(j, i));
        w.P(i, j) = w.P(j, i) = v;
        finite = finite && std::isfinite(v);
      }
      w.P(j, j) += 2.0 * s.SK(j, j);
      finite = finite && std::isfinite(w.P(j, j));
    }
    if (!finite) return false;
  }
  return true;
}

// x from xbar_0 and U (dynamics with b), the cost, and (with_gradient) the
// costates pi_k and the gradients qt, rt of the cost at (x, U).
template <int Nx, int Nu, int Ng>
double RiccatiEngine<Nx, Nu, Ng>::SimulateAndGradient(bool with_gradient) {
  Scratch& s = s_;
  x_[0] = xbar0_;
  double cost = 0.0;
  for (int k = 0; k <= n_; ++k) {
    const Stage& st = stages_[k];
    SetAx(st.Q, x_[k], s.qx);
    if (k < n_) {
      SetAx(st.R, u_[k], s.ru);
      SetAx(st.S, x_[k], s.sx);
      cost += 0.5 * (x_[k].dot(s.qx) + u_[k].dot(s.ru)) + u_[k].dot(s.sx) + st.q.dot(x_[k]) +
              st.r.dot(u_[k]);
      AddAtx(1.0, st.S, u_[k], s.qx);
      s.ru += s.sx;
      x_[k + 1] = st.b;
      AddAx(1.0, st.A, x_[k], x_[k + 1]);
      AddAx(1.0, st.B, u_[k], x_[k + 1]);
      work_[k].rt = s.ru + st.r;
    } else {
      cost += 0.5 * x_[k].dot(s.qx) + st.q.dot(x_[k]);
    }
    work_[k].qt = s.qx + st.q;
  }
  if (with_gradient) CostateGradient();
  return cost;
}

// The adjoint pass at the last simulated point: the costates pi_k and the
// reduced gradient gu_k = dcost/du_k.
template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::CostateGradient() {
  pi_[n_] = work_[n_].qt;
  for (int k = n_ - 1; k >= 0; --k) {
    Work& w = work_[k];
    w.gu = w.rt;
    AddAtx(1.0, stages_[k].B, pi_[k + 1], w.gu);
    pi_[k] = w.qt;
    AddAtx(1.0, stages_[k].A, pi_[k + 1], pi_[k]);
  }
}

// Backward vector pass: p_k and the feedforward kff from the gradients.
template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::VectorPass() {
  Scratch& s = s_;
  work_[n_].p = qk(n_);
  for (int k = n_ - 1; k >= 0; --k) {
    Work& w = work_[k];
    const Stage& st = stages_[k];
    const Work& nx = work_[k + 1];
    s.v = nx.p;
    AddAx(1.0, nx.P, bk(k), s.v);
    s.qu = rk(k);
    AddAtx(1.0, Bk(k), s.v, s.qu);
    s.qx = qk(k);
    AddAtx(1.0, st.A, s.v, s.qx);
    if (w.use_inverse) {
      w.kff.setZero();
      AddAx(-1.0, w.Quu_inv, s.qu, w.kff);
    } else {
      w.kff = -s.qu;
      w.llt.solveInPlace(w.kff);
    }
    w.p = s.qx;
    AddAtx(1.0, w.K, s.qu, w.p);
  }
}

// Forward pass from the initial residual: the step (delta = true, stored
// in dx, du and the new multipliers in pi_new) or, for an LQ problem, the
// solution itself.
template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::ForwardPass(bool delta) {
  work_[0].dx = xbar0_work_;
  for (int k = 0; k <= n_; ++k) {
    Work& w = work_[k];
    w.pi_new = w.p;
    AddAx(1.0, w.P, w.dx, w.pi_new);
    if (k == n_) break;
    const Stage& st = stages_[k];
    w.du = w.kff;
    AddAx(1.0, w.K, w.dx, w.du);
    VecX& next = work_[k + 1].dx;
    next = bk(k);
    AddAx(1.0, st.A, w.dx, next);
    AddAx(1.0, st.B, w.du, next);
  }
  if (!delta) {
    for (int k = 0; k <= n_; ++k) {
      x_[k] = work_[k].dx;
      if (k < n_) u_[k] = work_[k].du;
      pi_[k] = work_[k].pi_new;
    }
  }
}

template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::RecoverInequalitySteps() {
  VecG& dg = s_.dg;
  VecG& g = s_.g;
  for (int k = 0; k <= n_; ++k) {
    Work& w = work_[k];
    const Stage& st = stages_[k];
    RowProduct(k, w.dx, w.du, &dg);
    RowValues(k, &g);
    for (int i = 0; i < ng(); ++i) {
      for (int side = 0; side < 2; ++side) {
        w.dt(i, side) = w.dlam(i, side) = w.ds(i, side) = w.dnu(i, side) = 0.0;
        if (!w.has(i, side)) continue;
        const double cd = Sign(side) * dg[i];
        const double t = w.t(i, side), lam = w.lam(i, side);
        const double rp = Margin(k, i, side, g) + w.s(i, side) - t;
        double ds = 0.0;
        if (st.soft[i]) {
          const double s = w.s(i, side), nu = w.nu(i, side);
          const double rs = st.l1[i] + st.l2[i] * s - lam - nu;
          const double W = lam / t;
          const double e = (w.rc(i, side) + lam * rp) / t;
          ds = -(rs + e + w.rcs(i, side) / s + W * cd) / w.Z(i, side);
          w.ds(i, side) = ds;
          w.dnu(i, side) = (-w.rcs(i, side) - nu * ds) / s;
        }
        w.dt(i, side) = cd + ds + rp;
        w.dlam(i, side) = (-w.rc(i, side) - lam * w.dt(i, side)) / t;
      }
    }
  }
}

// The largest a <= cap keeping t, lam, s, nu >= 0.
template <int Nx, int Nu, int Ng>
double RiccatiEngine<Nx, Nu, Ng>::MaxStep(double cap) const {
  double a = cap;
  auto limit = [&a](double v, double dv) {
    if (dv < 0.0) a = std::min(a, -v / dv);
  };
  for (int k = 0; k <= n_; ++k) {
    const Work& w = work_[k];
    for (int i = 0; i < ng(); ++i) {
      for (int side = 0; side < 2; ++side) {
        if (!w.has(i, side)) continue;
        limit(w.t(i, side), w.dt(i, side));
        limit(w.lam(i, side), w.dlam(i, side));
        if (stages_[k].soft[i]) {
          limit(w.s(i, side), w.ds(i, side));
          limit(w.nu(i, side), w.dnu(i, side));
        }
      }
    }
  }
  return a;
}

template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::TakeStep(double a) {
  for (int k = 0; k <= n_; ++k) {
    Work& w = work_[k];
    x_[k] += a * w.dx;
    if (k < n_) u_[k] += a * w.du;
    pi_[k] += a * (w.pi_new - pi_[k]);
    w.t += a * w.dt;
    w.lam += a * w.dlam;
    w.s += a * w.ds;
    w.nu += a * w.dnu;
  }
}

// KKT residuals of the QP at the iterate (infinity norms).
template <int Nx, int Nu, int Ng>
void RiccatiEngine<Nx, Nu, Ng>::Residuals(RiccatiQpInfo* info) const {
  Scratch& s = s_;
  double stat = 0.0, eq = (xbar0_ - x_[0]).template lpNorm<Eigen::Infinity>(), ineq = 0.0;
  for (int k = 0; k <= n_; ++k) {
    const Stage& st = stages_[k];
    const Work& w = work_[k];
    s.mult = w.lam.col(0) - w.lam.col(1);  // d/dg of -sum lam sign (g - b)
    s.gx = st.q - pi_[k];
    AddAx(1.0, st.Q, x_[k], s.gx);
    AddAtx(-1.0, st.C, s.mult, s.gx);
    if (k < n_) {
      AddAtx(1.0, st.S, u_[k], s.gx);
      AddAtx(1.0, st.A, pi_[k + 1], s.gx);
      s.gu = st.r;
      AddAx(1.0, st.R, u_[k], s.gu);
      AddAx(1.0, st.S, x_[k], s.gu);
      AddAtx(-1.0, st.D, s.mult, s.gu);
      AddAtx(1.0, st.B, pi_[k + 1], s.gu);
      stat = std::max(stat, s.gu.template lpNorm<Eigen::Infinity>());
      s.e = st.b - x_[k + 1];
      AddAx(1.0, st.A, x_[k], s.e);
      AddAx(1.0, st.B, u_[k], s.e);
      eq = std::max(eq, s.e.template lpNorm<Eigen::Infinity>());
    }
    stat = std::max(stat, s.gx.template lpNorm<Eigen::Infinity>());
    RowValues(k, &s.g);
    for (int i = 0; i < ng(); ++i) {
      for (int side = 0; side < 2; ++side) {
        if (!w.has(i, side)) continue;
        // The side's primal residual y + s - t (t >= 0: below -tol only
        // when the row is violated).
        ineq = std::max(ineq, std::abs(Margin(k, i, side, s.g) + w.s(i, side) - w.t(i, side)));
        if (st.soft[i]) {
          const double rs = st.l1[i] + st.l2[i] * w.s(i, side) - w.lam(i, side) - w.nu(i, side);
          stat = std::max(stat, std::abs(rs));
        }
      }
    }
  }
  info->stationarity = stat;
  info->equality = eq;
  info->inequality = std::max(0.0, ineq);
}

}  // namespace internal
}  // namespace nmpc

#endif  // NMPC_OCP_RICCATI_QP_H_
