#include "gp/kernel_sums.h"

#define NMPC_KERNEL_SUMS_NAME KernelSumsBaseline
#include "gp/kernel_sums_impl.h"

namespace nmpc {
namespace internal {

namespace {
bool HasAvx2() {
#if defined(NMPC_HAVE_AVX2_KERNEL) && (defined(__x86_64__) || defined(__i386__))
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}
}  // namespace

KernelSumsFn KernelSums() {
#if defined(NMPC_HAVE_AVX2_KERNEL)
  static const KernelSumsFn fn = HasAvx2() ? &KernelSumsAvx2 : &KernelSumsBaseline;
#else
  static const KernelSumsFn fn = &KernelSumsBaseline;
#endif
  return fn;
}

const char* KernelSumsVariant() { return KernelSums() == &KernelSumsBaseline ? "baseline" : "avx2"; }

}  // namespace internal
}  // namespace nmpc
