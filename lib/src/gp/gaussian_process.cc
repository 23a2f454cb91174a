#include "nmpc/gp/gaussian_process.h"

#include "gp/kernel_sums.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <ceres/gradient_problem.h>
#include <ceres/gradient_problem_solver.h>

namespace nmpc {
namespace {

constexpr int kMaxInputDim = internal::kKernelSumsMaxDim;

std::string RowCol(int row, int col) {
  return "row " + std::to_string(row) + ", column " + std::to_string(col);
}

// Throws std::invalid_argument naming what makes (X, y) unusable.
void ValidateData(const Eigen::MatrixXd& X, const Eigen::VectorXd& y) {
  if (X.rows() != y.size()) {
    throw std::invalid_argument("GP data: " + std::to_string(X.rows()) + " inputs but " +
                                std::to_string(y.size()) + " targets");
  }
  if (X.rows() < 3) {
    throw std::invalid_argument("GP data: " + std::to_string(X.rows()) +
                                " points, at least 3 are needed");
  }
  if (X.cols() < 1 || X.cols() > kMaxInputDim) {
    throw std::invalid_argument("GP data: input dimension " + std::to_string(X.cols()) +
                                " outside 1 .. " + std::to_string(kMaxInputDim));
  }
  for (int i = 0; i < X.rows(); ++i) {
    for (int j = 0; j < X.cols(); ++j) {
      if (!std::isfinite(X(i, j))) {
        throw std::invalid_argument("GP data: non-finite input at " + RowCol(i, j));
      }
    }
    if (!std::isfinite(y[i])) {
      throw std::invalid_argument("GP data: non-finite target at row " + std::to_string(i));
    }
  }
  std::vector<int> order(X.rows());
  std::iota(order.begin(), order.end(), 0);
  auto less = [&X](int a, int b) {
    for (int j = 0; j < X.cols(); ++j) {
      if (X(a, j) != X(b, j)) return X(a, j) < X(b, j);
    }
    return false;
  };
  std::sort(order.begin(), order.end(), less);
  for (size_t k = 1; k < order.size(); ++k) {
    if (!less(order[k - 1], order[k]) && !less(order[k], order[k - 1])) {
      const int a = std::min(order[k - 1], order[k]), b = std::max(order[k - 1], order[k]);
      throw std::invalid_argument("GP data: rows " + std::to_string(a) + " and " +
                                  std::to_string(b) + " have identical inputs");
    }
  }
}

// Kernel matrix sf^2 exp(-1/2 |a - b|^2) of the columns of `xs` (d x n,
// already divided by the length scales).
Eigen::MatrixXd KernelMatrix(const Eigen::MatrixXd& xs, double sf2) {
  const int n = static_cast<int>(xs.cols());
  Eigen::MatrixXd K(n, n);
  for (int j = 0; j < n; ++j) {
    K(j, j) = sf2;
    for (int i = j + 1; i < n; ++i) {
      K(i, j) = K(j, i) = sf2 * std::exp(-0.5 * (xs.col(i) - xs.col(j)).squaredNorm());
    }
  }
  return K;
}

// The unconstrained parameters p of L-BFGS and the bounded hyperparameters:
//   sf = sf_max s(p_0),  l_j = l_max s(p_j)   (s the logistic function)
//   sn^2 = exp(2 p_last) + floor^2
// so that d log sf / d p_0 = 1 - s(p_0), likewise for l, and
// d log sn / d p_last = exp(2 p_last) / sn^2.
struct Bounds {
  double sf_max, l_max, floor;

  static double Logistic(double p) { return 1.0 / (1.0 + std::exp(-p)); }
  static double Logit(double r) { return std::log(r / (1.0 - r)); }

  // theta = (log sf, log l.., log sn) and d theta / d p (diagonal).
  void ToTheta(const Eigen::VectorXd& p, Eigen::VectorXd* theta, Eigen::VectorXd* dtheta) const {
    const int m = static_cast<int>(p.size());
    theta->resize(m);
    dtheta->resize(m);
    for (int i = 0; i + 1 < m; ++i) {
      const double s = Logistic(p[i]);
      (*theta)[i] = std::log(i == 0 ? sf_max : l_max) + std::log(s);
      (*dtheta)[i] = 1.0 - s;
    }
    const double e2 = std::exp(2.0 * p[m - 1]);
    (*theta)[m - 1] = 0.5 * std::log(e2 + floor * floor);
    (*dtheta)[m - 1] = e2 / (e2 + floor * floor);
  }

  Eigen::VectorXd FromHyper(const GpHyperparameters& h) const {
    const int L = static_cast<int>(h.length_scales.size());
    Eigen::VectorXd p(L + 2);
    auto inside = [](double r) { return std::min(std::max(r, 1e-6), 1.0 - 1e-6); };
    p[0] = Logit(inside(h.signal_std / sf_max));
    for (int j = 0; j < L; ++j) p[1 + j] = Logit(inside(h.length_scales[j] / l_max));
    p[L + 1] = 0.5 * std::log(std::max(h.noise_std * h.noise_std - floor * floor, 1e-300));
    return p;
  }
};

// -LML over the unconstrained parameters, for L-BFGS.
class NegativeLml : public ceres::FirstOrderFunction {
 public:
  NegativeLml(Eigen::MatrixXd xs, Eigen::VectorXd ys, int params, const Bounds& bounds)
      : xs_(std::move(xs)), ys_(std::move(ys)), params_(params), bounds_(bounds) {}

  bool Evaluate(const double* p, double* cost, double* gradient) const override {
    const Eigen::VectorXd pv = Eigen::Map<const Eigen::VectorXd>(p, params_);
    if (!pv.allFinite() || pv.cwiseAbs().maxCoeff() > 40.0) return false;
    Eigen::VectorXd theta, dtheta, g;
    bounds_.ToTheta(pv, &theta, &dtheta);
    double lml = 0.0;
    if (!GaussianProcess::LogMarginalLikelihood(xs_, ys_, theta, &lml,
                                                gradient ? &g : nullptr)) {
      return false;
    }
    *cost = -lml;
    if (gradient != nullptr) {
      Eigen::Map<Eigen::VectorXd>(gradient, params_) = -g.cwiseProduct(dtheta);
    }
    return std::isfinite(*cost);
  }
  int NumParameters() const override { return params_; }

 private:
  Eigen::MatrixXd xs_;
  Eigen::VectorXd ys_;
  int params_;
  Bounds bounds_;
};

}  // namespace

bool GaussianProcess::LogMarginalLikelihood(const Eigen::MatrixXd& xs, const Eigen::VectorXd& ys,
                                            const Eigen::VectorXd& theta, double* lml,
                                            Eigen::VectorXd* gradient) {
  const int n = static_cast<int>(xs.rows()), d = static_cast<int>(xs.cols());
  const int L = static_cast<int>(theta.size()) - 2;
  if (L != 1 && L != d) return false;
  const double sf2 = std::exp(2.0 * theta[0]), sn2 = std::exp(2.0 * theta[L + 1]);
  Eigen::VectorXd inv_l(d);
  for (int j = 0; j < d; ++j) inv_l[j] = std::exp(-theta[1 + (L == 1 ? 0 : j)]);
  const Eigen::MatrixXd scaled = (xs * inv_l.asDiagonal()).transpose();  // d x n
  const Eigen::MatrixXd Kf = KernelMatrix(scaled, sf2);
  Eigen::MatrixXd Ky = Kf;
  Ky.diagonal().array() += sn2;
  const Eigen::LLT<Eigen::MatrixXd> llt(Ky);
  if (llt.info() != Eigen::Success) return false;
  const Eigen::VectorXd alpha = llt.solve(ys);
  const double log_det = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  *lml = -0.5 * ys.dot(alpha) - 0.5 * log_det - 0.5 * n * std::log(2.0 * M_PI);
  if (!std::isfinite(*lml)) return false;
  if (gradient == nullptr) return true;
  // W = alpha alpha' - Ky^{-1};  dLML/dtheta = 1/2 sum_ij W_ij dK_ij/dtheta.
  Eigen::MatrixXd W = -llt.solve(Eigen::MatrixXd::Identity(n, n));
  W.noalias() += alpha * alpha.transpose();
  gradient->setZero(L + 2);
  (*gradient)[0] = (W.array() * Kf.array()).sum();  // dK/dlog sf = 2 Kf
  (*gradient)[L + 1] = sn2 * W.trace();             // dK/dlog sn = 2 sn^2 I
  Eigen::VectorXd gl = Eigen::VectorXd::Zero(d);
  for (int j = 0; j < n; ++j) {
    for (int i = j + 1; i < n; ++i) {
      const double wk = W(i, j) * Kf(i, j);  // counted twice: i < j and j < i
      gl.array() += wk * (scaled.col(i) - scaled.col(j)).array().square();
    }
  }
  // dK/dlog l_d = Kf (x_d - x'_d)^2 / l_d^2; the 1/2 and the pair symmetry cancel.
  if (L == 1) {
    (*gradient)[1] = gl.sum();
  } else {
    gradient->segment(1, d) = gl;
  }
  return gradient->allFinite();
}

GaussianProcess GaussianProcess::Fit(const Eigen::MatrixXd& X, const Eigen::VectorXd& y,
                                     const GpOptions& options, GpTrainingSummary* summary) {
  ValidateData(X, y);
  if (!(options.min_noise_std > 0.0) || !(options.max_jitter >= 0.0) ||
      !(options.max_signal_std > 0.0) || !(options.max_length_scale > 0.0) ||
      options.max_iterations < 0 || options.hyperparameter_points < 0) {
    throw std::invalid_argument(
        "GpOptions: min_noise_std must be > 0, max_jitter >= 0, max_iterations and "
        "hyperparameter_points >= 0");
  }
  const int n = static_cast<int>(X.rows()), d = static_cast<int>(X.cols());
  GaussianProcess gp;
  gp.input_mean_ = X.colwise().mean().transpose();
  gp.input_std_.resize(d);
  for (int j = 0; j < d; ++j) {
    const double s = std::sqrt((X.col(j).array() - gp.input_mean_[j]).square().sum() / n);
    gp.input_std_[j] = s > 0.0 ? s : 1.0;  // a constant input carries no information
  }
  gp.output_mean_ = y.mean();
  const double ystd = std::sqrt((y.array() - gp.output_mean_).square().sum() / n);
  gp.output_std_ = ystd > 0.0 ? ystd : 1.0;

  const int L = options.ard ? d : 1;
  GpHyperparameters h = options.initial;
  if (h.length_scales.size() == 0) h.length_scales = Eigen::VectorXd::Ones(L);
  if (h.length_scales.size() != L || !(h.signal_std > 0) || !(h.noise_std > 0) ||
      !(h.length_scales.array() > 0).all()) {
    throw std::invalid_argument("GpOptions::initial: signal_std, noise_std and " +
                                std::to_string(L) + " length scales must be > 0");
  }

  GpTrainingSummary local;
  GpTrainingSummary* sum = summary ? summary : &local;
  if (options.optimize) {
    const int m = options.hyperparameter_points == 0 ? n : std::min(n, options.hyperparameter_points);
    Eigen::MatrixXd xs(m, d);
    Eigen::VectorXd ys(m);
    for (int k = 0; k < m; ++k) {
      const int row = static_cast<int>((static_cast<long>(k) * n) / m);
      xs.row(k) = (X.row(row).transpose() - gp.input_mean_).cwiseQuotient(gp.input_std_).transpose();
      ys[k] = (y[row] - gp.output_mean_) / gp.output_std_;
    }
    const Bounds bounds{options.max_signal_std, options.max_length_scale, options.min_noise_std};
    Eigen::VectorXd p = bounds.FromHyper(h);
    auto* fn = new NegativeLml(xs, ys, L + 2, bounds);
    double c0 = 0.0;
    if (!fn->Evaluate(p.data(), &c0, nullptr)) {
      delete fn;
      throw std::invalid_argument("GP data: kernel matrix not positive definite at the "
                                  "initial hyperparameters");
    }
    sum->initial_log_likelihood = -c0;
    ceres::GradientProblem problem(fn);  // takes ownership
    ceres::GradientProblemSolver::Options so;
    so.line_search_direction_type = ceres::LBFGS;
    so.max_num_iterations = options.max_iterations;
    so.logging_type = ceres::SILENT;
    so.function_tolerance = 1e-10;
    so.gradient_tolerance = 1e-8;
    ceres::GradientProblemSolver::Summary s;
    ceres::Solve(so, problem, p.data(), &s);
    double c1 = 0.0;
    if (problem.Evaluate(p.data(), &c1, nullptr) && -c1 >= sum->initial_log_likelihood) {
      sum->final_log_likelihood = -c1;
      Eigen::VectorXd theta, dtheta;
      bounds.ToTheta(p, &theta, &dtheta);
      h.signal_std = std::exp(theta[0]);
      h.length_scales = theta.segment(1, L).array().exp().matrix();
      h.noise_std = std::exp(theta[L + 1]);
    } else {
      sum->final_log_likelihood = sum->initial_log_likelihood;  // keep the start
    }
    sum->iterations = static_cast<int>(s.iterations.size());
    sum->report = s.BriefReport();
  }
  gp.hyper_ = h;
  gp.Condition(X, y, options.max_jitter);
  sum->jitter = gp.jitter_;
  return gp;
}

void GaussianProcess::Condition(const Eigen::MatrixXd& X_raw, const Eigen::VectorXd& y_raw,
                                double max_jitter) {
  ValidateData(X_raw, y_raw);
  const int n = static_cast<int>(X_raw.rows()), d = static_cast<int>(X_raw.cols());
  x_raw_ = X_raw;
  y_raw_ = y_raw;
  max_jitter_ = max_jitter;
  const Eigen::VectorXd& l = hyper_.length_scales;
  in_scale_.resize(d);
  for (int j = 0; j < d; ++j) in_scale_[j] = 1.0 / (input_std_[j] * l[l.size() == 1 ? 0 : j]);
  xs_ = (X_raw.rowwise() - input_mean_.transpose()) * in_scale_.asDiagonal();
  xs_sqnorm_ = xs_.rowwise().squaredNorm();
  const double sf2 = hyper_.signal_std * hyper_.signal_std;
  const double sn2 = hyper_.noise_std * hyper_.noise_std;
  // Targets spread near 1e154 already overflow output_std itself.
  if (VarianceOverflows(output_std_, hyper_.signal_std, hyper_.noise_std)) {
    std::ostringstream why;  // %g-like: to_string would print 1e153 in 150 digits
    why << "GP: output_std " << output_std_ << " with signal_std " << hyper_.signal_std
        << " and noise_std " << hyper_.noise_std
        << ": the predictive variance overflows (the targets' spread is too large)";
    throw std::invalid_argument(why.str());
  }
  const Eigen::MatrixXd Kf = KernelMatrix(xs_.transpose(), sf2);
  const Eigen::VectorXd ys = (y_raw.array() - output_mean_) / output_std_;
  jitter_ = 0.0;
  for (double rel = 0.0;; rel = rel == 0.0 ? 1e-10 : rel * 10.0) {
    if (rel > max_jitter * (1.0 + 1e-9)) {
      throw std::invalid_argument("GP: kernel matrix of " + std::to_string(n) +
                                  " points is not positive definite even with jitter " +
                                  std::to_string(max_jitter) + " sf^2");
    }
    Eigen::MatrixXd K = Kf;
    K.diagonal().array() += sn2 + rel * sf2;
    llt_.compute(K);
    if (llt_.info() == Eigen::Success) {
      jitter_ = rel * sf2;
      break;
    }
  }
  weights_ = (output_std_ * sf2) * llt_.solve(ys);
  xq_.resize(d);
  if (!std::isfinite(Mean(input_mean_)) || !std::isfinite(Variance(input_mean_))) {
    throw std::invalid_argument("GP: the model's prediction at input_mean is not finite");
  }
}

GaussianProcess GaussianProcess::Subset(const std::vector<int>& rows) const {
  Eigen::MatrixXd X(rows.size(), input_dim());
  Eigen::VectorXd y(rows.size());
  for (size_t k = 0; k < rows.size(); ++k) {
    if (rows[k] < 0 || rows[k] >= size()) throw std::invalid_argument("GP subset: bad row");
    X.row(k) = x_raw_.row(rows[k]);
    y[k] = y_raw_[rows[k]];
  }
  GaussianProcess gp = *this;
  gp.Condition(X, y, max_jitter_);
  return gp;
}

std::vector<int> GaussianProcess::FarthestPointRows(int m) const {
  const int n = size();
  m = std::max(0, std::min(m, n));
  std::vector<int> rows;
  if (m == 0) return rows;
  Eigen::VectorXd dist = Eigen::VectorXd::Constant(n, INFINITY);
  int next = 0;
  for (int k = 0; k < m; ++k) {
    rows.push_back(next);
    dist = dist.cwiseMin((xs_.rowwise() - xs_.row(next)).rowwise().squaredNorm());
    dist.maxCoeff(&next);
  }
  return rows;
}

double GaussianProcess::Mean(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  double m = 0.0;
  MeanAndGradient(x.data(), &m, nullptr);
  return m;
}

void GaussianProcess::MeanAndGradient(const double* x, double* mean, double* gradient) const {
  const int d = input_dim();
  xq_ = (Eigen::Map<const Eigen::VectorXd>(x, d) - input_mean_).cwiseProduct(in_scale_);
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxInputDim, 1> g(d);
  double sum = 0.0;
  internal::KernelSums()(xs_.data(), xs_sqnorm_.data(), weights_.data(), size(), d, xq_.data(),
                         &sum, gradient != nullptr ? g.data() : nullptr);
  *mean = output_mean_ + sum;
  if (gradient == nullptr) return;
  // d/dxq sum_i w_i k_i = sum_i w_i k_i (xs_i - xq), then chain through the scaling.
  g -= sum * xq_;
  Eigen::Map<Eigen::VectorXd>(gradient, d) = g.cwiseProduct(in_scale_);
}

double GaussianProcess::Variance(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  const double sf2 = hyper_.signal_std * hyper_.signal_std;
  const Eigen::VectorXd xq = (x - input_mean_).cwiseProduct(in_scale_);
  const Eigen::VectorXd k =
      sf2 * ((xs_.rowwise() - xq.transpose()).rowwise().squaredNorm().array() * -0.5).exp().matrix();
  const double v = sf2 - k.dot(llt_.solve(k));
  return output_std_ * output_std_ * std::max(v, 0.0);
}

}  // namespace nmpc
