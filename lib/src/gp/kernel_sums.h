// The inner loop of a GP's mean and gradient (gaussian_process.cc):
//   k_i = exp(-|xq - xs_i|^2 / 2),  sum = sum_i w_i k_i,  g = xs' (w .* k),
// over the n scaled training inputs xs (n x d, column-major). Compiled twice,
// for the baseline x86-64 and for AVX2 + FMA (kernel_sums_avx2.cc), and
// chosen once at run time by what the CPU supports: Eigen vectorises exp()
// four doubles wide with AVX2, which makes the GP controllers about 4x
// faster (docs/gp.md). Only raw pointers cross between the two, so the two
// builds of Eigen never share an object.
#ifndef NMPC_SRC_GP_KERNEL_SUMS_H_
#define NMPC_SRC_GP_KERNEL_SUMS_H_

namespace nmpc {
namespace internal {

// Input dimensions up to this (GaussianProcess::kMaxInputDim).
constexpr int kKernelSumsMaxDim = 32;

// sum = sum_i w_i k_i; gradient_part (d entries, may be null) = xs' (w .* k).
using KernelSumsFn = void (*)(const double* xs, const double* xs_sqnorm, const double* weights,
                              int n, int d, const double* xq, double* sum,
                              double* gradient_part);

void KernelSumsBaseline(const double* xs, const double* xs_sqnorm, const double* weights, int n,
                        int d, const double* xq, double* sum, double* gradient_part);
void KernelSumsAvx2(const double* xs, const double* xs_sqnorm, const double* weights, int n,
                    int d, const double* xq, double* sum, double* gradient_part);

// The fastest variant this CPU runs (decided once); "baseline" or "avx2".
KernelSumsFn KernelSums();
const char* KernelSumsVariant();

}  // namespace internal
}  // namespace nmpc

#endif  // NMPC_SRC_GP_KERNEL_SUMS_H_
