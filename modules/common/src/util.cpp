#include <pss/common/detail/util.h>

#include <omp.h>

#include <cctype>

namespace pss {
namespace detail {

int threadCount(int threads) { return threads > 0 ? threads : omp_get_max_threads(); }

std::string toLower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace detail
}  // namespace pss
