// Save / Load of a GaussianProcess: the text format of docs/gp_file_format.md.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <istream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "nmpc/gp/gaussian_process.h"

namespace nmpc {
namespace {

constexpr int kFormatVersion = 1;
// Conditioning factors an N x N matrix (O(N^3)): more points than this would
// take minutes and gigabytes, so a file claiming them is rejected.
constexpr int kMaxPoints = 5000;

class Reader {
 public:
  Reader(std::istream& in, const std::string& name) : path_(name), in_(in) {}

  [[noreturn]] void Fail(const std::string& what) const {
    throw std::runtime_error(path_ + ":" + std::to_string(line_no_) + ": " + what);
  }

  // The next line's words; fails at end of file.
  std::vector<std::string> Next(const char* expecting) {
    std::string line;
    if (!std::getline(in_, line)) {
      ++line_no_;
      Fail(std::string("file ends early, expected ") + expecting);
    }
    ++line_no_;
    std::istringstream s(line);
    std::vector<std::string> words;
    for (std::string w; s >> w;) words.push_back(w);
    return words;
  }

  double Number(const std::string& word, const char* field) const {
    size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(word, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != word.size()) Fail(std::string(field) + ": '" + word + "' is not a number");
    if (!std::isfinite(v)) Fail(std::string(field) + ": value is not finite");
    return v;
  }

  // A line "key v1 .. vn" with exactly `count` numbers.
  std::vector<double> Field(const char* key, int count) {
    const std::vector<std::string> w = Next(key);
    if (w.empty() || w[0] != key) {
      Fail(std::string("expected '") + key + "', found '" + (w.empty() ? "" : w[0]) + "'");
    }
    if (static_cast<int>(w.size()) - 1 != count) {
      Fail(std::string(key) + ": expected " + std::to_string(count) + " values, found " +
           std::to_string(w.size() - 1));
    }
    std::vector<double> v;
    for (size_t i = 1; i < w.size(); ++i) v.push_back(Number(w[i], key));
    return v;
  }

  int Integer(const char* key, int lo, int hi) {
    const double v = Field(key, 1)[0];
    if (v != std::floor(v) || v < lo || v > hi) {
      Fail(std::string(key) + " must be a whole number in " + std::to_string(lo) + " .. " +
           std::to_string(hi));
    }
    return static_cast<int>(v);
  }

  double Positive(const char* key) {
    const double v = Field(key, 1)[0];
    if (!(v > 0.0)) Fail(std::string(key) + " must be > 0");
    return v;
  }

  int line() const { return line_no_; }

 private:
  std::string path_;
  std::istream& in_;
  int line_no_ = 0;
};

Eigen::VectorXd ToVector(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

}  // namespace

void GaussianProcess::Save(const std::string& path) const {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) throw std::runtime_error(path + ": cannot write GP file");
  const int d = input_dim();
  auto row = [f](const char* key, const Eigen::VectorXd& v) {
    std::fprintf(f, "%s", key);
    for (int i = 0; i < v.size(); ++i) std::fprintf(f, " %.17g", v[i]);
    std::fprintf(f, "\n");
  };
  std::fprintf(f, "nmpc_gp %d\n", kFormatVersion);
  std::fprintf(f, "input_dim %d\npoints %d\n", d, size());
  std::fprintf(f, "signal_std %.17g\nnoise_std %.17g\n", hyper_.signal_std, hyper_.noise_std);
  std::fprintf(f, "length_scale_count %d\n", static_cast<int>(hyper_.length_scales.size()));
  row("length_scales", hyper_.length_scales);
  row("input_mean", input_mean_);
  row("input_std", input_std_);
  std::fprintf(f, "output_mean %.17g\noutput_std %.17g\nmax_jitter %.17g\n", output_mean_,
               output_std_, max_jitter_);
  std::fprintf(f, "data\n");
  for (int i = 0; i < size(); ++i) {
    for (int j = 0; j < d; ++j) std::fprintf(f, "%.17g ", x_raw_(i, j));
    std::fprintf(f, "%.17g\n", y_raw_[i]);
  }
  std::fprintf(f, "end\n");
  if (std::fclose(f) != 0) throw std::runtime_error(path + ": error while writing GP file");
}

GaussianProcess GaussianProcess::Load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open GP file");
  return Parse(in, path);
}

GaussianProcess GaussianProcess::Parse(std::istream& in, const std::string& name) {
  Reader r(in, name);
  {
    const std::vector<std::string> w = r.Next("header");
    if (w.size() != 2 || w[0] != "nmpc_gp") r.Fail("not an nmpc GP file (header 'nmpc_gp 1')");
    if (w[1] != std::to_string(kFormatVersion)) {
      r.Fail("format version '" + w[1] + "' is not supported (this build reads " +
             std::to_string(kFormatVersion) + ")");
    }
  }
  GaussianProcess gp;
  const int d = r.Integer("input_dim", 1, 32);
  const int n = r.Integer("points", 3, kMaxPoints);
  gp.hyper_.signal_std = r.Positive("signal_std");
  gp.hyper_.noise_std = r.Positive("noise_std");
  const int L = r.Integer("length_scale_count", 1, d);
  if (L != 1 && L != d) r.Fail("length_scale_count must be 1 or input_dim");
  gp.hyper_.length_scales = ToVector(r.Field("length_scales", L));
  if (!(gp.hyper_.length_scales.array() > 0).all()) r.Fail("length_scales must be > 0");
  gp.input_mean_ = ToVector(r.Field("input_mean", d));
  gp.input_std_ = ToVector(r.Field("input_std", d));
  if (!(gp.input_std_.array() > 0).all()) r.Fail("input_std must be > 0");
  gp.output_mean_ = r.Field("output_mean", 1)[0];
  gp.output_std_ = r.Positive("output_std");
  // Condition() checks this too; here the message names the field's line.
  if (VarianceOverflows(gp.output_std_, gp.hyper_.signal_std, gp.hyper_.noise_std)) {
    r.Fail("output_std: with signal_std and noise_std the predictive variance overflows");
  }
  const double max_jitter = r.Field("max_jitter", 1)[0];
  if (!(max_jitter >= 0.0)) r.Fail("max_jitter must be >= 0");
  if (const auto w = r.Next("'data'"); w.size() != 1 || w[0] != "data") r.Fail("expected 'data'");
  // Rows are read before anything of size n is allocated: a short file
  // that claims many points fails at its end, cheaply.
  std::vector<double> values;
  for (int i = 0; i < n; ++i) {
    const std::vector<std::string> w = r.Next("a data row");
    if (static_cast<int>(w.size()) != d + 1) {
      r.Fail("data row " + std::to_string(i) + ": expected " + std::to_string(d + 1) +
             " values, found " + std::to_string(w.size()));
    }
    for (const std::string& word : w) values.push_back(r.Number(word, "data"));
  }
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>
      rows(values.data(), n, d + 1);
  const Eigen::MatrixXd X = rows.leftCols(d);
  const Eigen::VectorXd y = rows.col(d);
  if (const auto w = r.Next("'end'"); w.size() != 1 || w[0] != "end") {
    r.Fail("expected 'end' after " + std::to_string(n) + " data rows");
  }
  try {
    gp.Condition(X, y, max_jitter);  // checks, too, that the prediction is finite
  } catch (const std::invalid_argument& e) {
    r.Fail(e.what());
  }
  return gp;
}

}  // namespace nmpc
