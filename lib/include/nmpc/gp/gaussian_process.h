// Gaussian-process regression with a squared-exponential kernel (paper
// section V, eqs. 29-32).
//
// Inputs are standardised per dimension, xs = (x - mu_x) / sigma_x, the
// output likewise, ys = (y - mu_y) / sigma_y. On standardised data
//   k(a, b) = sf^2 exp(-1/2 sum_d (a_d - b_d)^2 / l_d^2)
// with one length scale for all d (isotropic, the paper's kernel) or one per
// dimension (ARD), and observation noise sn^2. With K the kernel matrix of
// the n training inputs and alpha = (K + sn^2 I)^{-1} ys:
//   mean(x)     = mu_y + sigma_y k(x)' alpha                       (eq. 29)
//   variance(x) = sigma_y^2 (sf^2 - k(x)' (K + sn^2 I)^{-1} k(x))  (eq. 30, latent f)
// Hyperparameters theta = log(sf, l, sn) maximise the log marginal likelihood
//   log p(ys | X) = -1/2 ys' alpha - 1/2 log det(K + sn^2 I) - n/2 log 2 pi  (eq. 32)
// with its analytic gradient 1/2 tr((alpha alpha' - (K + sn^2 I)^{-1}) dK/dtheta),
// by L-BFGS (ceres::GradientProblem).
//
//   nmpc::GaussianProcess gp = nmpc::GaussianProcess::Fit(X, y, {});
//   double m = gp.Mean(x);                         // Eigen::VectorXd x
//   gp.MeanAndGradient(x.data(), &m, grad.data()); // analytic, vectorised
//   auto mj = gp.Mean(x_jet);                      // templated: Jets flow through
//
// A fitted GP is immutable but for scratch buffers used by Mean and
// MeanAndGradient: those make no allocation, and one GP is for one thread.
#ifndef NMPC_GP_GAUSSIAN_PROCESS_H_
#define NMPC_GP_GAUSSIAN_PROCESS_H_

#include <cmath>
#include <iosfwd>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace nmpc {

struct GpHyperparameters {
  double signal_std = 1.0;         // sf, on standardised outputs
  Eigen::VectorXd length_scales;   // l: 1 entry (isotropic) or one per input
  double noise_std = 0.1;          // sn, on standardised outputs
};

struct GpOptions {
  bool ard = false;             // one length scale per input dimension
  bool optimize = true;         // maximise the LML; false: keep `initial`
  GpHyperparameters initial;    // start (empty length_scales: 1 per entry)
  int max_iterations = 100;     // L-BFGS iterations
  // Optimise the hyperparameters on at most this many points (evenly spaced
  // in the data order), then condition on all of them; 0 means all. The LML
  // costs O(n^3) per evaluation: 400 points keep training the four paper GPs
  // of 1000 points well under 10 s. The paper (section VI) suggests the same.
  int hyperparameter_points = 400;
  double min_noise_std = 1e-4;  // sn floor, keeps K + sn^2 I positive definite
  // Upper bounds of sf and l (standardised units) during training. Smooth,
  // noiseless residuals otherwise drive the LML towards huge sf and l (seen:
  // sf 455, l 1400), where the weights alpha grow so large that their
  // cancellation makes the mean noisy at the 1e-9 level, enough to stall a
  // Gauss-Newton line search. 30 keeps the paper GPs' accuracy (docs/gp.md).
  double max_signal_std = 30.0;
  double max_length_scale = 30.0;
  // Jitter added to the diagonal when the Cholesky factorisation fails:
  // tried 1e-10, 1e-9, ... up to this, relative to sf^2.
  double max_jitter = 1e-4;
};

struct GpTrainingSummary {
  double initial_log_likelihood = 0.0;  // on the hyperparameter points
  double final_log_likelihood = 0.0;
  int iterations = 0;
  double jitter = 0.0;                  // added to the diagonal, if any
  std::string report;                   // Ceres' brief report
};

class GaussianProcess {
 public:
  GaussianProcess() = default;

  // X: n x d training inputs (one per row), y: n targets. Throws
  // std::invalid_argument naming the problem: fewer than 3 points, a
  // non-finite value (row, column), two identical inputs (their rows), a
  // size mismatch, or a kernel matrix that no bounded jitter makes positive
  // definite.
  static GaussianProcess Fit(const Eigen::MatrixXd& X, const Eigen::VectorXd& y,
                             const GpOptions& options, GpTrainingSummary* summary = nullptr);

  // The same hyperparameters and standardisation, conditioned on `rows` of
  // the training set only (subset of data, for the sparse variants).
  GaussianProcess Subset(const std::vector<int>& rows) const;

  // Up to m rows chosen by greedy farthest-point sampling in the
  // standardised, length-scaled input space, starting from row 0.
  std::vector<int> FarthestPointRows(int m) const;

  int input_dim() const { return static_cast<int>(input_mean_.size()); }
  int size() const { return static_cast<int>(xs_.rows()); }
  bool empty() const { return xs_.rows() == 0; }
  const GpHyperparameters& hyperparameters() const { return hyper_; }

  double Mean(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  // Mean and d mean / dx (input_dim() entries), vectorised over the set.
  void MeanAndGradient(const double* x, double* mean, double* gradient) const;
  double Variance(const Eigen::Ref<const Eigen::VectorXd>& x) const;

  // The mean for any scalar (double or ceres::Jet): one kernel evaluation per
  // training point, so derivatives flow through exp().
  template <typename T>
  T Mean(const T* x) const {
    using std::exp;
    const int d = input_dim();
    T acc = T(0.0);
    // Scaled input; small fixed bound so the loop needs no heap.
    constexpr int kMaxDim = 32;
    T xs[kMaxDim];
    for (int j = 0; j < d && j < kMaxDim; ++j) xs[j] = (x[j] - T(input_mean_[j])) * T(in_scale_[j]);
    for (int i = 0; i < size(); ++i) {
      T s = T(0.0);
      for (int j = 0; j < d; ++j) {
        const T diff = xs[j] - T(xs_(i, j));
        s += diff * diff;
      }
      acc += T(weights_[i]) * exp(T(-0.5) * s);
    }
    return T(output_mean_) + acc;
  }

  // log p(ys | X) of standardised data for hyperparameters theta =
  // (log sf, log l_1 .. log l_L, log sn), and its gradient if asked. False
  // when K + sn^2 I is not positive definite.
  static bool LogMarginalLikelihood(const Eigen::MatrixXd& xs, const Eigen::VectorXd& ys,
                                    const Eigen::VectorXd& theta, double* lml,
                                    Eigen::VectorXd* gradient);

  // Save to / load from the text format of docs/gp_file_format.md. Load
  // throws std::runtime_error naming the file, line and problem.
  void Save(const std::string& path) const;
  static GaussianProcess Load(const std::string& path);
  // The same from a stream; `name` stands for the file in messages.
  static GaussianProcess Parse(std::istream& in, const std::string& name);

  // Raw parts, for the file format and tests.
  const Eigen::VectorXd& input_mean() const { return input_mean_; }
  const Eigen::VectorXd& input_std() const { return input_std_; }
  double output_mean() const { return output_mean_; }
  double output_std() const { return output_std_; }

 private:
  // Builds the factorisation and prediction weights from the members set by
  // Fit or Load. Throws std::invalid_argument when no jitter helps.
  void Condition(const Eigen::MatrixXd& X_raw, const Eigen::VectorXd& y_raw,
                 double max_jitter);
  // The predictive variance is output_std^2 (sf^2 + sn^2) at most: true when
  // that is not a finite double (Condition throws; the file reader names
  // output_std's line first).
  static bool VarianceOverflows(double output_std, double signal_std, double noise_std) {
    return !std::isfinite(output_std * output_std *
                          (signal_std * signal_std + noise_std * noise_std));
  }

  GpHyperparameters hyper_;
  Eigen::VectorXd input_mean_, input_std_;
  double output_mean_ = 0.0, output_std_ = 1.0;
  double max_jitter_ = 1e-4, jitter_ = 0.0;
  Eigen::MatrixXd x_raw_;        // n x d, as given (for Save and Subset)
  Eigen::VectorXd y_raw_;
  Eigen::VectorXd in_scale_;     // 1 / (sigma_x l), per input
  // n x d standardised, length-scaled inputs: column-major, so the kernel's
  // n distances come from d vectorised column operations.
  Eigen::MatrixXd xs_;
  Eigen::VectorXd xs_sqnorm_;    // |xs_i|^2
  Eigen::VectorXd weights_;      // sigma_y sf^2 alpha
  Eigen::LLT<Eigen::MatrixXd> llt_;  // of K + sn^2 I (standardised)
  // Scratch for Mean / MeanAndGradient (sized at conditioning).
  mutable Eigen::VectorXd xq_;
};

}  // namespace nmpc

#endif  // NMPC_GP_GAUSSIAN_PROCESS_H_
