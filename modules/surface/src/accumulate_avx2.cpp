// Compiled with -mavx2 -mfma (see CMakeLists.txt); only called when the CPU has both.
#define PSS_ACC_NS avx2
#define PSS_ACC_SIMDLEN simdlen(4)
#include "accumulate_impl.h"

namespace pss {
namespace detail {
Accumulators accumulatorsAvx2(int kernel, int mode, bool normals) {
  return avx2::pickKernel(kernel, mode, normals);
}
}  // namespace detail
}  // namespace pss
