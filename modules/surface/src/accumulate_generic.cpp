#define PSS_ACC_NS generic
#define PSS_ACC_SIMDLEN
#include "accumulate_impl.h"

namespace pss {
namespace detail {
Accumulators accumulatorsGeneric(int kernel, int mode, bool normals) {
  return generic::pickKernel(kernel, mode, normals);
}
}  // namespace detail
}  // namespace pss
