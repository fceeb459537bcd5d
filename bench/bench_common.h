#pragma once
// Shared helpers of the benchmark suites: timing, per-run peak memory, data lookup.
#include <chrono>
#include <string>

namespace pss {
namespace bench {

/** Wall-clock seconds since an arbitrary epoch. */
inline double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/** CPU seconds used by this process so far (all threads). */
double cpuSeconds();

/** Resets the kernel's peak-RSS mark of this process (Linux /proc/self/clear_refs "5"). */
void resetPeakMemory();
/** Peak resident set size since the last reset, in MiB (VmHWM). */
double peakMemoryMiB();

/** The shared data folder (env PSS_SHARED_DATA, else ../shared/data beside the repository),
 *  or "" when it does not exist. */
std::string sharedDataDir();

/** The options every suite takes: -quick, -case NAME, -repeats N (others are left to the suite). */
struct SuiteOptions {
  bool quick = false;  ///< smaller clouds: a smoke run, not for the record
  std::string only;    ///< run only this case ("" = all)
  int repeats = 3;     ///< best of this many runs per measurement
};
SuiteOptions parseSuiteOptions(int argc, char** argv);

/** Formats a number for a BENCH line ("nan" for NaN). */
std::string fmt(double v, int precision = 4);

}  // namespace bench
}  // namespace pss
