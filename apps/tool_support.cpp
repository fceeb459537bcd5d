#include "tool_support.h"

#include <chrono>
#include <cctype>
#include <cstdio>

namespace pss {
namespace tools {

double parsePositive(const std::string& option, const std::string& text) {
  const double v = parseDouble(option, text);
  if (!(v > 0.0)) throw UsageError("option " + option + ": " + text + " must be positive");
  return v;
}

int parseIntAtLeast(const std::string& option, const std::string& text, int min) {
  const int v = parseInt(option, text);
  if (v < min) throw UsageError("option " + option + ": " + text + " must be at least " + std::to_string(min));
  return v;
}

std::vector<std::string> OptionParser::parse(int argc, char** argv, bool& help) const {
  std::vector<std::string> files;
  help = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help" || a == "-help") {
      help = true;
      return files;
    }
    // "-0.5" and "-.5" are values (file names), not options.
    if (!(a.size() > 1 && a[0] == '-' && !std::isdigit(static_cast<unsigned char>(a[1])) && a[1] != '.')) {
      files.push_back(a);
      continue;
    }
    bool done = false;
    for (const auto& [name, set] : flags_)
      if (a == name) {
        set();
        done = true;
        break;
      }
    if (done) continue;
    const ValueSetter* setter = nullptr;
    for (const auto& [name, set] : values_)
      if (a == name) setter = &set;
    if (!setter) throw UsageError("unknown option '" + a + "' (see " + tool_ + " -h)");
    if (i + 1 >= argc) throw UsageError("option " + a + " needs a value");
    (*setter)(a, argv[++i]);
  }
  return files;
}

void requireCloudPaths(std::initializer_list<const std::string*> paths) {
  for (const std::string* f : paths) {
    if (f->empty()) continue;
    try {
      pss::io::formatFromPath(*f);
    } catch (const pcl::PCLException&) {
      throw UsageError("'" + *f + "': unknown extension (use .pcd or .ply)");
    }
  }
}

void OptionParser::requireInputAndOutput(const std::vector<std::string>& files) const {
  if (files.size() != 2)
    throw UsageError("expected an input and an output file, got " + std::to_string(files.size()) + " file argument" +
                     (files.size() == 1 ? "" : "s") + " (see " + tool_ + " -h)");
}

Heartbeat::Heartbeat(const char* tool, std::function<std::string()> message) {
  worker_ = std::thread([this, tool, message] {
    const auto start = std::chrono::steady_clock::now();
    std::unique_lock<std::mutex> lock(mutex_);
    while (!cv_.wait_for(lock, std::chrono::seconds(5), [this] { return done_; })) {
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::fprintf(stderr, "[%s] %s ... %.0f s\n", tool, message().c_str(), s);
    }
  });
}

Heartbeat::~Heartbeat() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    done_ = true;
  }
  cv_.notify_all();
  worker_.join();
}

std::string withThreads(int threads) {
  return "with " + std::to_string(threads) + (threads == 1 ? " thread" : " threads");
}

void printSkipped(std::size_t count) {
  if (count == 0) return;
  pcl::console::print_info("Skipped ");
  pcl::console::print_value("%zu", count);
  pcl::console::print_info(" input points with non-finite coordinates\n");
}

void printOption(const char* text, const std::string& def) {
  pcl::console::print_info("%s", text);
  if (!def.empty()) {
    pcl::console::print_info(" (default: ");
    pcl::console::print_value("%s", def.c_str());
    pcl::console::print_info(")");
  }
  pcl::console::print_info("\n");
}

void printThreadsHelp(bool identical_note) {
  using pcl::console::print_info;
  if (!identical_note) {
    print_info("    -threads N       = OpenMP threads, N >= 1 (default: all cores, or OMP_NUM_THREADS)\n");
    return;
  }
  print_info("    -threads N       = OpenMP threads, N >= 1 (default: all cores, or OMP_NUM_THREADS); the\n");
  print_info("                       output is byte-identical for every N\n");
}

void printHelpTail(const char* verbose_text) {
  using pcl::console::print_info;
  print_info("    -v               = %s\n", verbose_text);
  print_info("    -h, --help       = this help\n");
  print_info("  Exit status: 0 on success, 1 on bad input or failure, 2 on a bad command line;\n");
  print_info("  on failure no output file is written.\n");
}

}  // namespace tools
}  // namespace pss
