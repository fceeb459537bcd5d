#include <pss/common/detail/util.h>

#include <omp.h>

#include <cctype>
#include <cstdio>

namespace pss {
namespace detail {

int threadCount(int threads) { return threads > 0 ? threads : omp_get_max_threads(); }

std::string toLower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string lowerExtension(const std::string& path) {
  const std::size_t dot = path.find_last_of('.');
  const std::size_t slash = path.find_last_of('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return toLower(path.substr(dot));
}

std::string formatNumber(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

}  // namespace detail
}  // namespace pss
