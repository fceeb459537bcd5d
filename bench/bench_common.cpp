#include "bench_common.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <sys/resource.h>
#include <sys/stat.h>

namespace pss {
namespace bench {

double cpuSeconds() {
  struct rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void resetPeakMemory() {
  std::ofstream f("/proc/self/clear_refs");
  if (f) f << "5";
}

double peakMemoryMiB() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmHWM:", 0) == 0) {
      std::istringstream is(line.substr(6));
      double kb = 0;
      is >> kb;
      return kb / 1024.0;
    }
  }
  return std::nan("");
}

std::string sharedDataDir() {
  struct stat st;
  if (const char* env = std::getenv("PSS_SHARED_DATA")) {
    if (stat(env, &st) == 0 && S_ISDIR(st.st_mode)) return env;
  }
  const std::string d = PSS_SHARED_DATA_DIR;
  if (stat(d.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) return d;
  return "";
}

std::string fmt(double v, int precision) {
  if (std::isnan(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*g", precision, v);
  return buf;
}

SuiteOptions parseSuiteOptions(int argc, char** argv) {
  SuiteOptions o;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "-case") && i + 1 < argc) o.only = argv[++i];
    if (!std::strcmp(argv[i], "-repeats") && i + 1 < argc) o.repeats = std::max(1, std::atoi(argv[++i]));
    if (!std::strcmp(argv[i], "-quick")) o.quick = true;
  }
  return o;
}

}  // namespace bench
}  // namespace pss
