#pragma once
// Shared scaffolding of the command-line tools (app layer only): strict option parsing (one
// OptionParser), the PCL console guard, a progress heartbeat, the common help lines, and one
// main() frame with the exit-code convention of every tool: 0 success, 1 bad input or failure
// (one "[tool] error: ..." line), 2 bad command line. Bodies of the non-inline parts:
// tool_support.cpp (library pss_tools).
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>

#include <pcl/PCLPointCloud2.h>
#include <pcl/point_types.h>
#include <pcl/console/print.h>
#include <pcl/console/time.h>
#include <pcl/exceptions.h>

#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <mutex>
#include <new>
#include <stdexcept>
#include <initializer_list>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace pss {
namespace tools {

/** A bad command line: printed as one line, exit code 2 (like most Unix tools). */
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/** A finite number, the whole text consumed (pcl::console::parse_argument takes "abc" as 0). */
inline double parseDouble(const std::string& option, const std::string& text) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v))
    throw UsageError("option " + option + ": '" + text + "' is not a number");
  return v;
}

/** An int, the whole text consumed. */
inline int parseInt(const std::string& option, const std::string& text) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || v < INT_MIN || v > INT_MAX)
    throw UsageError("option " + option + ": '" + text + "' is not an integer");
  return static_cast<int>(v);
}

/** A positive number ("option -x: v must be positive" otherwise). */
double parsePositive(const std::string& option, const std::string& text);

/** An int >= \a min ("option -x: v must be at least min" otherwise). */
int parseIntAtLeast(const std::string& option, const std::string& text, int min);

/** \throws UsageError naming the first of \a paths (empty ones are skipped) whose extension is
 *  not a cloud format the tools read and write (.pcd, .ply). */
void requireCloudPaths(std::initializer_list<const std::string*> paths);

/** The options of one tool and what each does, scanned in command-line order. An argument
 *  starting with '-' and not with "-<digit>" or "-." is an option; every other argument is a
 *  file. -h, --help and -help ask for the help. */
class OptionParser {
public:
  using ValueSetter = std::function<void(const std::string& option, const std::string& value)>;

  explicit OptionParser(std::string tool) : tool_(std::move(tool)) {}
  /** An option without a value. */
  void flag(const std::string& name, std::function<void()> set) { flags_.emplace_back(name, std::move(set)); }
  /** An option with a value; \a set parses it and throws UsageError naming the option. */
  void value(const std::string& name, ValueSetter set) { values_.emplace_back(name, std::move(set)); }
  /** Scans argv[1..]; returns the file arguments in order. Stops with help = true at a help
   *  option. Throws UsageError on an unknown option or a missing value. */
  std::vector<std::string> parse(int argc, char** argv, bool& help) const;
  /** Throws UsageError unless \a files are exactly an input and an output. */
  void requireInputAndOutput(const std::vector<std::string>& files) const;

private:
  std::string tool_;
  std::vector<std::pair<std::string, std::function<void()>>> flags_;
  std::vector<std::pair<std::string, ValueSetter>> values_;
};

/** Prints "[tool] <message()> ... N s" to stderr every five seconds until destroyed, so that
 *  a long job is visibly alive. */
class Heartbeat {
public:
  Heartbeat(const char* tool, std::function<std::string()> message);
  ~Heartbeat();
  Heartbeat(const Heartbeat&) = delete;
  Heartbeat& operator=(const Heartbeat&) = delete;

private:
  std::mutex mutex_;
  std::condition_variable cv_;
  bool done_ = false;
  std::thread worker_;
};

/** "with N thread(s)", for progress lines. */
std::string withThreads(int threads);

/** The -threads help line(s); \a identical_note adds that the output does not depend on N. */
void printThreadsHelp(bool identical_note = true);

/** Runs \a work under a Heartbeat of \a message; a pcl::PCLException becomes an
 *  InvalidInputError naming \a input. Returns the milliseconds it took. */
template <typename Work>
double runTimed(const char* tool, std::function<std::string()> message, const std::string& input, Work&& work);

/** "Skipped N input points with non-finite coordinates" (nothing for 0). */
void printSkipped(std::size_t count);

/** One option line of -h: the text, then " (default: D)" unless \a def is empty. */
void printOption(const char* text, const std::string& def = "");

/** The last help lines of every tool: -v (\a verbose_text), -h and the exit status. */
void printHelpTail(const char* verbose_text = "also show PCL's own reader/writer messages");

/** what() of a pcl::PCLException without PCL's leading ": ". */
inline std::string messageOf(const pcl::PCLException& e) {
  std::string m = e.what();
  if (m.rfind(": ", 0) == 0) m.erase(0, 2);
  return m;
}

/** Silences PCL's console while PCL's readers and writers run: their failures come back as one
 *  exception message, so their own multi-line output would only repeat it. */
class QuietPcl {
public:
  explicit QuietPcl(bool keep) : previous_(pcl::console::getVerbosityLevel()), keep_(keep) {
    if (!keep_) pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  }
  ~QuietPcl() {
    if (!keep_) pcl::console::setVerbosityLevel(previous_);
  }
  QuietPcl(const QuietPcl&) = delete;
  QuietPcl& operator=(const QuietPcl&) = delete;

private:
  pcl::console::VERBOSITY_LEVEL previous_;
  bool keep_;
};

/** Fails early, before any work, on an output path that cannot be written: a missing
 *  directory or a directory in place of the file. */
inline void checkOutputPath(const std::string& output) {
  const std::filesystem::path out(output);
  const std::filesystem::path dir = out.has_parent_path() ? out.parent_path() : std::filesystem::path(".");
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw pss::IOError("cannot write '" + output + "': the directory '" + dir.string() + "' does not exist");
  if (std::filesystem::is_directory(out, ec)) throw pss::IOError("cannot write '" + output + "': it is a directory");
}

/** Parses a named choice with \a parse (e.g. pss::kernelFromString); an unknown name is a
 *  usage error naming the option. */
template <typename F>
auto parseName(const std::string& option, const std::string& text, F parse) {
  try {
    return parse(text);
  } catch (const pcl::PCLException&) {
    throw UsageError("option " + option + ": unknown value '" + text + "'");
  }
}

/** Loads \a path (PCD or PLY, checked by pss::io) with PCL's console quiet unless \a verbose,
 *  prints "Loaded <what> <path> [ms : N points]" and the available fields, and refuses an
 *  empty cloud and one without x y z. */
inline pss::io::CloudFields loadInput(const std::string& path, bool verbose, pcl::PCLPointCloud2& blob,
                                      const std::string& what = "input", Eigen::Vector4f* origin = nullptr,
                                      Eigen::Quaternionf* orientation = nullptr) {
  using namespace pcl::console;
  TicToc tt;
  tt.tic();
  {
    QuietPcl quiet(verbose);
    pss::io::loadCloud(path, blob, origin, orientation);
  }
  const double ms = tt.toc();
  const pss::io::CloudFields f = pss::io::describeFields(blob);
  print_info("Loaded %s ", what.c_str());
  print_value("%s ", path.c_str());
  print_info("[");
  print_value("%g", ms);
  print_info(" ms : ");
  print_value("%zu", f.points);
  print_info(" points");
  if (f.height > 1) {
    print_info(", organized ");
    print_value("%u x %u", f.width, f.height);
  }
  print_info("]\n");
  print_info("Available dimensions: ");
  print_value("%s\n", f.list().c_str());
  if (f.points == 0) throw pss::InvalidInputError(what + " cloud '" + path + "' is empty");
  if (!f.has_xyz) throw pss::InvalidInputError("'" + path + "' has no x y z fields (it has: " + f.list() + ")");
  return f;
}

/** Prints "Saved <path> [ms : detail]" (or "[ms]" without detail). */
inline void printSaved(const std::string& path, double ms, const std::string& detail = "") {
  using namespace pcl::console;
  print_info("Saved ");
  print_value("%s ", path.c_str());
  print_info("[");
  print_value("%g", ms);
  print_info(" ms");
  if (!detail.empty()) {
    print_info(" : ");
    print_value("%s", detail.c_str());
  }
  print_info("]\n");
}

/** The main() of a tool: help without arguments or with -h, usage errors as exit code 2,
 *  every other failure as one line and exit code 1.
 *  \param parse  Settings(int argc, char** argv, bool& help), throws UsageError
 *  \param run    int(const Settings&) */
template <typename Parse, typename Run, typename Help>
int toolMain(const char* tool, int argc, char** argv, Parse parse, Run run, Help help_text) {
  using pcl::console::print_error;
  if (argc < 2) {
    help_text();
    return 2;
  }
  decltype(parse(argc, argv, std::declval<bool&>())) settings;
  try {
    bool help = false;
    settings = parse(argc, argv, help);
    if (help) {
      help_text();
      return 0;
    }
  } catch (const UsageError& e) {
    print_error("[%s] error: %s\n", tool, e.what());
    return 2;
  }
  try {
    return run(settings);
  } catch (const pcl::PCLException& e) {
    // pss::InvalidInputError and pss::IOError derive from pcl::PCLException.
    print_error("[%s] error: %s\n", tool, messageOf(e).c_str());
  } catch (const std::bad_alloc&) {
    print_error("[%s] error: out of memory on '%s'\n", tool, settings.input.c_str());
  } catch (const std::exception& e) {
    print_error("[%s] error: %s\n", tool, e.what());
  }
  return 1;
}

/** \brief Calls run(PointT{}, "type name") with the point type the input's fields pick:
 *  pss::PointEllipsoid, pss::PointRadius, pcl::PointNormal, else pcl::PointXYZ (the order every
 *  tool reads its input in). */
template <typename F>
int dispatchPointType(const pss::io::CloudFields& fields, F&& run) {
  if (fields.has_ellipsoid) return run(pss::PointEllipsoid(), "pss::PointEllipsoid");
  if (fields.has_radius) return run(pss::PointRadius(), "pss::PointRadius");
  if (fields.has_normals) return run(pcl::PointNormal(), "pcl::PointNormal");
  return run(pcl::PointXYZ(), "pcl::PointXYZ");
}

/** \brief The common start of a tool's run: checks the output path, loads the input and calls
 *  run(PointT{}, blob, fields, "type name") with the point type its fields pick (dispatchPointType). */
template <typename F>
int loadAndDispatch(const std::string& input, const std::string& output, bool verbose, F&& run,
                    Eigen::Vector4f* origin = nullptr, Eigen::Quaternionf* orientation = nullptr) {
  checkOutputPath(output);
  pcl::PCLPointCloud2 blob;
  const pss::io::CloudFields fields = loadInput(input, verbose, blob, "input", origin, orientation);
  return dispatchPointType(fields, [&](auto point, const char* name) { return run(point, blob, fields, name); });
}

template <typename Work>
double runTimed(const char* tool, std::function<std::string()> message, const std::string& input, Work&& work) {
  pcl::console::TicToc tt;
  tt.tic();
  Heartbeat heartbeat(tool, std::move(message));
  try {
    work();
  } catch (const pcl::PCLException& e) {
    throw pss::InvalidInputError("'" + input + "': " + messageOf(e));
  }
  return tt.toc();
}

}  // namespace tools
}  // namespace pss
