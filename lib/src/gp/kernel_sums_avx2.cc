// Compiled with -mavx2 -mfma (lib/CMakeLists.txt); called only when the CPU
// has both (kernel_sums.cc). Eigen is renamed in this file: its inline
// templates, built here for AVX2, then never merge at link time with the
// baseline copies the rest of the library uses (which would put AVX2
// instructions in front of a CPU without them, or the reverse).
#include "gp/kernel_sums.h"

#define Eigen nmpc_avx2_Eigen
#define NMPC_KERNEL_SUMS_NAME KernelSumsAvx2
#include "gp/kernel_sums_impl.h"
