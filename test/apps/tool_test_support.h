#pragma once
// Shared scaffolding of the end-to-end tests of the command-line tools: run a tool in a
// directory with "OUT" and "DATA" in its arguments replaced, capture exit code, stdout and
// stderr.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

namespace pss {
namespace test {

/** Exit code and output of one run of a tool. */
struct ToolResult {
  int code = -1;
  std::string out, err;
  /** The non-empty lines of stderr. */
  std::vector<std::string> errLines() const {
    std::vector<std::string> lines;
    std::istringstream in(err);
    std::string l;
    while (std::getline(in, l))
      if (!l.empty()) lines.push_back(l);
    return lines;
  }
};

/** A new, empty scratch folder under the system's temporary folder, named \a prefix_XXXXXX. */
inline std::filesystem::path makeScratchDir(const std::string& prefix) {
  std::string tmpl = (std::filesystem::temp_directory_path() / (prefix + "_XXXXXX")).string();
  if (::mkdtemp(&tmpl[0]) == nullptr) ADD_FAILURE() << "cannot create a scratch folder " << tmpl;
  return tmpl;
}

/** The current test's own empty output folder below \a dir: out_<test name> ('/' as '_'). */
inline std::filesystem::path freshTestDir(const std::filesystem::path& dir) {
  std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  for (char& c : name)
    if (c == '/') c = '_';
  const std::filesystem::path out = dir / ("out_" + name);
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(out);
  return out;
}

/** The whole file, bytes as they are ("" when it cannot be read). */
inline std::string readFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/** Runs \a exe in \a cwd with \a args, where "OUT" stands for \a out and "DATA" for \a data;
 *  \a env is put before the command (e.g. "OMP_NUM_THREADS=1"). stdout and stderr are
 *  captured through files in \a out, removed afterwards. */
inline ToolResult runTool(const std::string& exe, const std::filesystem::path& cwd, const std::filesystem::path& out,
                          const std::string& data, std::string args, const std::string& env = "") {
  for (std::size_t p; (p = args.find("OUT")) != std::string::npos;) args.replace(p, 3, out.string());
  for (std::size_t p; (p = args.find("DATA")) != std::string::npos;) args.replace(p, 4, data);
  const std::filesystem::path so = out / ".stdout.txt", se = out / ".stderr.txt";
  const std::string cmd = "cd '" + cwd.string() + "' && " + env + " '" + exe + "' " + args + " > '" + so.string() +
                          "' 2> '" + se.string() + "' < /dev/null";
  const int status = std::system(cmd.c_str());
  ToolResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = readFile(so);
  r.err = readFile(se);
  std::filesystem::remove(so);
  std::filesystem::remove(se);
  return r;
}

/** The names of the files in \a dir (a failed run must leave none behind). */
inline std::vector<std::string> fileNames(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) names.push_back(e.path().filename().string());
  return names;
}

/** One bad command line of a tool and the one-line error it must give. */
struct BadCase {
  const char* name;
  const char* args;    ///< OUT = output directory, DATA = bundled data
  const char* expect;  ///< substring of the one stderr line
  int code;            ///< 1 bad input, 2 bad command line
};

/** The checks of a failed run of \a tool on a bad command line: exit code c.code, no file
 *  left in the output directory (\a outputs after the run), and exactly one stderr line that
 *  starts with "[tool] error: " and contains c.expect. */
inline void expectOneLineError(const ToolResult& r, const BadCase& c, const std::string& tool,
                               const std::vector<std::string>& outputs) {
  EXPECT_EQ(r.code, c.code) << "stderr: " << r.err;
  EXPECT_TRUE(outputs.empty()) << "left " << outputs.size() << " file(s), e.g. " << (outputs.empty() ? "" : outputs[0]);
  const auto lines = r.errLines();
  ASSERT_EQ(lines.size(), 1u) << "stderr:\n" << r.err;
  EXPECT_NE(lines[0].find("[" + tool + "] error: "), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find(c.expect), std::string::npos) << "expected '" << c.expect << "' in: " << lines[0];
}

/** gtest names the parameterised cases by BadCase::name. */
inline void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

}  // namespace test
}  // namespace pss
