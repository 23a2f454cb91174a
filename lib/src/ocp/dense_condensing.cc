// The condensed QP of RiccatiEngine::EnableCondensing (riccati_qp.h), on
// dynamic sizes, compiled once. Every product writes into a buffer the
// constructor sized (a temporary of a dynamic size would allocate).
#include <cmath>
#include <limits>

#include "nmpc/ocp/riccati_qp.h"

namespace nmpc {
namespace internal {

void DenseCondensingDeleter::operator()(DenseCondensing* d) const { delete d; }

DenseCondensing::DenseCondensing(int horizon, int nx, int nu, int ng)
    : n_(horizon),
      nx_(nx),
      nu_(nu),
      ng_(ng),
      qp_(1, 1, horizon * nu, (horizon + 1) * ng),
      box_(horizon * nu) {
  const int nU = n_ * nu_;
  stages_.resize(n_ + 1);
  for (Stage& st : stages_) st.Reset(nx, nu, ng);
  G_.assign(n_ + 1, Eigen::MatrixXd::Zero(nx, nU));
  Phi_.assign(n_ + 1, Eigen::MatrixXd::Zero(nx, nx));
  lam_.assign(n_ + 1, Eigen::MatrixXd::Zero(ng, 2));
  slack_.assign(n_ + 1, Eigen::MatrixXd::Zero(ng, 2));
  box_lam_.assign(n_ + 1, Eigen::MatrixXd::Zero(nu, 2));
  c_.assign(n_ + 1, Eigen::VectorXd::Zero(nx));
  x_.assign(n_ + 1, Eigen::VectorXd::Zero(nx));
  pi_.assign(n_ + 1, Eigen::VectorXd::Zero(nx));
  xbar0_.setZero(nx);
  g_.setZero(nU);
  U_.setZero(nU);
  U0_.setZero(nU);
  start_.setZero(nU);
  box_lo_.setConstant(nU, -INFINITY);
  box_hi_.setConstant(nU, INFINITY);
  grad_.setZero(nU);
  k0_.setZero(nu);
  v_.setZero(nx);
  vu_.setZero(nu);
  mu_.setZero(ng);
  H_.setZero(nU, nU);
  F_.setZero(nU, nx);
  KU_.setZero(nU, nx);
  K0_.setZero(nu, nx);
  QG_.setZero(nx, nU);
  SG_.setZero(nu, nU);
  Qr_.setZero(nx, nx);
  QPhi_.setZero(nx, nx);
  llt_.compute(Eigen::MatrixXd::Identity(nU, nU));  // sizes it
}

void DenseCondensing::Condense(double regularization, bool feedback) {
  regularization_ = regularization;
  // States at U = 0 and their sensitivities, forwards. G_k's columns from
  // k nu on stay zero (set by the constructor, never written).
  if (feedback) {
    c_[0].setZero();
    Phi_[0].setIdentity();
  } else {
    c_[0] = xbar0_;
  }
  for (int k = 0; k < n_; ++k) {
    const Stage& st = stages_[k];
    const int kc = Columns(k);
    c_[k + 1] = st.b;
    c_[k + 1].noalias() += st.A * c_[k];
    G_[k + 1].leftCols(kc).noalias() = st.A * G_[k].leftCols(kc);
    G_[k + 1].middleCols(kc, nu_) = st.B;
    if (feedback) Phi_[k + 1].noalias() = st.A * Phi_[k];
  }
  H_.setZero();
  g_.setZero();
  if (feedback) F_.setZero();
  for (int k = 0; k <= n_; ++k) {
    const Stage& st = stages_[k];
    const int kc = Columns(k);
    Qr_ = st.Q;
    Qr_.diagonal().array() += regularization_;
    const auto Gk = G_[k].leftCols(kc);
    if (kc > 0) {
      QG_.leftCols(kc).noalias() = Qr_ * Gk;
      H_.topLeftCorner(kc, kc).noalias() += Gk.transpose() * QG_.leftCols(kc);
      v_ = st.q;
      v_.noalias() += Qr_ * c_[k];
      g_.head(kc).noalias() += Gk.transpose() * v_;
      if (feedback) {
        QPhi_.noalias() = Qr_ * Phi_[k];
        F_.topRows(kc).noalias() += Gk.transpose() * QPhi_;
      }
    }
    if (k == n_) continue;
    // The input's own terms: E_k' S G_k, its transpose, E_k' R E_k.
    if (kc > 0) {
      SG_.leftCols(kc).noalias() = st.S * Gk;
      H_.block(kc, 0, nu_, kc) += SG_.leftCols(kc);
      H_.block(0, kc, kc, nu_) += SG_.leftCols(kc).transpose();
    }
    H_.block(kc, kc, nu_, nu_) += st.R;
    H_.diagonal().segment(kc, nu_).array() += regularization_;
    vu_ = st.r;
    vu_.noalias() += st.S * c_[k];
    g_.segment(kc, nu_) += vu_;
    if (feedback) F_.middleRows(kc, nu_).noalias() += st.S * Phi_[k];
  }
}

void DenseCondensing::DenseRows() {
  Stage& d = qp_.stage(0);
  for (int k = 0; k <= n_; ++k) {
    const Stage& st = stages_[k];
    const int kc = Columns(k);
    for (int i = 0; i < ng_; ++i) {
      const int m = k * ng_ + i;
      auto row = d.D.row(m);
      row.setZero();
      if (!std::isfinite(st.lo[i]) && !std::isfinite(st.hi[i])) {
        d.lo[m] = -INFINITY;
        d.hi[m] = INFINITY;
        d.soft[m] = false;
        continue;
      }
      if (kc > 0) row.head(kc).noalias() = st.C.row(i) * G_[k].leftCols(kc);
      if (k < n_) row.segment(kc, nu_) += st.D.row(i);
      const double offset = st.C.row(i).dot(c_[k]);
      d.lo[m] = st.lo[i] - offset;
      d.hi[m] = st.hi[i] - offset;
      d.soft[m] = st.soft[i];
      d.l1[m] = st.l1[i];
      d.l2[m] = st.l2[i];
    }
  }
}

void DenseCondensing::Recover(bool feedback, bool rows) {
  for (int k = 0; k <= n_; ++k) {
    const int kc = Columns(k);
    x_[k] = c_[k];
    if (feedback) x_[k].noalias() += Phi_[k] * xbar0_;
    if (kc > 0) x_[k].noalias() += G_[k].leftCols(kc) * U_.head(kc);
    if (!rows) {
      lam_[k].setZero();
      slack_[k].setZero();
    }
  }
  for (int k = n_; k >= 0; --k) {
    const Stage& st = stages_[k];
    Eigen::VectorXd& p = pi_[k];
    p = st.q;
    p.noalias() += st.Q * x_[k];
    p += regularization_ * x_[k];
    if (k < n_) {
      p.noalias() += st.S.transpose() * U_.segment(k * nu_, nu_);
      p.noalias() += st.A.transpose() * pi_[k + 1];
    }
    if (rows) {
      mu_ = lam_[k].col(1) - lam_[k].col(0);
      p.noalias() += st.C.transpose() * mu_;
    }
  }
}

RiccatiQpInfo DenseCondensing::Solve(const RiccatiQpOptions& o) {
  // As the recursion does: without rows one LQ solve of the regularised
  // problem; with rows the regularisation damps the interior point's
  // steps only (its residuals are the QP's own), so H is condensed without
  // it and the dense engine adds it.
  bool rows = false;
  for (const Stage& st : stages_) {
    rows = rows || st.lo.array().isFinite().any() || st.hi.array().isFinite().any();
  }
  Condense(rows ? 0.0 : o.regularization, false);
  DenseRows();
  Stage& d = qp_.stage(0);
  d.R = H_;
  d.r = g_;
  RiccatiQpOptions dense = o;
  if (!rows) dense.regularization = 0.0;  // already in H
  const RiccatiQpInfo info = qp_.Solve(dense);
  U_ = qp_.u(0);
  for (int k = 0; k <= n_; ++k) {
    box_lam_[k].setZero();
    if (!rows) continue;  // (the dense engine keeps a past solve's there)
    lam_[k] = qp_.multipliers(0).middleRows(k * ng_, ng_);
    slack_[k] = qp_.slacks(0).middleRows(k * ng_, ng_);
  }
  Recover(false, rows);
  return info;
}

RiccatiQpInfo DenseCondensing::SolveInputBox(const RiccatiQpOptions& o, bool warm) {
  RiccatiQpInfo info;
  // The recursion's projected Newton converges to the unregularised QP's
  // solution (the regularisation only damps its steps): the same here,
  // unless H alone is not positive definite on the free inputs, where the
  // regularised QP is solved instead (a damped step; its multipliers are
  // the regularised problem's).
  Condense(0.0, false);
  if (!warm) U_.setZero();
  box_.set_max_iterations(o.max_iterations);
  start_ = U_;  // for a second attempt
  BoxQp::Result r = box_.Solve(H_, g_, box_lo_, box_hi_, &U_);
  if (r == BoxQp::Result::kNotPositiveDefinite && o.regularization > 0.0) {
    Condense(o.regularization, false);
    U_ = start_;
    r = box_.Solve(H_, g_, box_lo_, box_hi_, &U_);
  }
  info.iterations = box_.iterations();
  info.converged = r == BoxQp::Result::kConverged;
  if (r == BoxQp::Result::kMaxIterations) info.message = "input-box QP reached its iteration cap";
  if (r == BoxQp::Result::kNotPositiveDefinite) {
    info.message = "condensed Hessian not positive definite on the free inputs";
  }
  // The box's multipliers from the gradient at the solution, and its KKT
  // conditions: BoxQp also stops where its search found no decrease, which
  // the recursion reports as not converged (the SQP then takes the
  // interior point).
  grad_ = g_;
  grad_.noalias() += H_ * U_;
  double scale = 1.0 + g_.lpNorm<Eigen::Infinity>(), kkt = 0.0;
  for (int j = 0; j < grad_.size(); ++j) scale = std::max(scale, std::abs(grad_[j] - g_[j]));
  for (int k = 0; k < n_; ++k) {
    for (int i = 0; i < nu_; ++i) {
      const int j = k * nu_ + i;
      const bool at_lo = U_[j] <= box_lo_[j], at_hi = U_[j] >= box_hi_[j];
      box_lam_[k](i, 0) = at_lo ? std::max(0.0, grad_[j]) : 0.0;
      box_lam_[k](i, 1) = at_hi ? std::max(0.0, -grad_[j]) : 0.0;
      const double wrong = at_lo && at_hi ? 0.0
                           : at_lo        ? -grad_[j]
                           : at_hi        ? grad_[j]
                                          : std::abs(grad_[j]);
      kkt = std::max(kkt, wrong);
    }
  }
  if (info.converged && !(kkt <= 1e-8 * scale)) {
    info.converged = false;
    info.message = "input-box QP stopped short of its KKT conditions";
  }
  Recover(false, false);
  return info;
}

bool DenseCondensing::Factorize(const RiccatiQpOptions& o) {
  Condense(o.regularization, true);
  llt_.compute(H_);
  if (llt_.info() != Eigen::Success) {
    // Rounding near a singular H, as the recursion's Quu (an input without
    // cost or effect makes both singular): once.
    ShiftDiagonalForRounding(&H_);
    llt_.compute(H_);
    if (llt_.info() != Eigen::Success) return false;
  }
  U0_ = -g_;
  llt_.solveInPlace(U0_);
  KU_ = -F_;
  llt_.solveInPlace(KU_);
  if (!U0_.allFinite() || !KU_.allFinite()) return false;
  K0_ = KU_.topRows(nu_);
  k0_ = U0_.head(nu_);
  return true;
}

void DenseCondensing::Expand() {
  U_ = U0_;
  U_.noalias() += KU_ * xbar0_;
  for (Eigen::MatrixXd& b : box_lam_) b.setZero();
  Recover(true, false);
}

}  // namespace internal
}  // namespace nmpc
