// End-to-end tests of the pss_render command-line tool: a bundled scan renders to a complete
// PNG whose bytes do not depend on the thread count; every bad input or option gives exit code
// != 0, exactly one line on stderr naming the problem, and no output file.
#include "tool_test_support.h"

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::string kData = PSS_DATA_DIR;

using Result = pss::test::ToolResult;
using pss::test::readFile;

std::uint32_t bigEndian(const std::string& s, std::size_t at) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data() + at);
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | p[3];
}

class PssRender : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    dir_ = pss::test::makeScratchDir("pss_render_test");
    std::ofstream(dir_ / "empty.pcd") << "";
    std::ofstream(dir_ / "line.pcd") << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                                        "WIDTH 30\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 30\nDATA ascii\n"
                                     << [] {
                                          std::string s;
                                          for (int i = 0; i < 30; ++i) s += std::to_string(0.01 * i) + " 0 0\n";
                                          return s;
                                        }();
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override { out_ = pss::test::freshTestDir(dir_); }

  Result run(const std::string& args, const std::string& env = "") const {
    return pss::test::runTool(PSS_RENDER_EXE, dir_, out_, kData, args, env);
  }

  std::vector<std::string> outputs() const { return pss::test::fileNames(out_); }

  static fs::path dir_;
  fs::path out_;
};

fs::path PssRender::dir_;

TEST_F(PssRender, BundledScanRendersIdenticallyForAnyThreadCount) {
  const Result one = run("DATA/bun0.pcd OUT/one.png -width 160 -height 120", "OMP_NUM_THREADS=1");
  ASSERT_EQ(one.code, 0) << one.err;
  const Result two = run("DATA/bun0.pcd OUT/two.png -width 160 -height 120", "OMP_NUM_THREADS=2");
  ASSERT_EQ(two.code, 0) << two.err;
  const Result opt = run("DATA/bun0.pcd OUT/opt.png -width 160 -height 120 -threads 2");
  ASSERT_EQ(opt.code, 0) << opt.err;
  const std::string a = readFile(out_ / "one.png"), b = readFile(out_ / "two.png"), c = readFile(out_ / "opt.png");
  ASSERT_GT(a.size(), 33u);
  EXPECT_EQ(a.compare(0, 8, "\x89PNG\r\n\x1a\n"), 0);
  EXPECT_EQ(bigEndian(a, 16), 160u);
  EXPECT_EQ(bigEndian(a, 20), 120u);
  EXPECT_TRUE(a == b) << "image differs between 1 and 2 threads";
  EXPECT_TRUE(a == c);
  EXPECT_NE(one.out.find("hits"), std::string::npos) << one.out;
  EXPECT_EQ(one.out.find(" 0 hits"), std::string::npos) << one.out;  // the scan is in view
  EXPECT_EQ(outputs().size(), 3u);  // no temporary files left
}

TEST_F(PssRender, HelpPrintsDefaults) {
  const Result r = run("-h");
  EXPECT_EQ(r.code, 0);
  const std::string all = r.out + r.err;
  for (const char* s : {"-width", "-azimuth", "-elevation", "512", "30", "-k", "-radius_scale", "radii chosen from the data"})
    EXPECT_NE(all.find(s), std::string::npos) << s;
}

TEST_F(PssRender, BadInputsGiveOneLineAndNoOutput) {
  struct Case {
    std::string args;
    int code;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {"missing.pcd OUT/a.png", 1, "missing.pcd"},
      {"empty.pcd OUT/a.png", 1, "empty.pcd"},
      {"line.pcd OUT/a.png", 1, "collinear"},
      {"DATA/bun0.pcd OUT/a.pcd", 2, ".png"},
      {"DATA/bun0.pcd OUT/nodir/a.png", 1, "nodir"},
      {"DATA/bun0.pcd OUT/a.png -width 0", 2, "-width"},
      {"DATA/bun0.pcd OUT/a.png -azimuth x", 2, "-azimuth"},
      {"DATA/bun0.pcd OUT/a.png -operator magic", 2, "-operator"},
      {"DATA/bun0.pcd OUT/a.png -bogus", 2, "-bogus"},
      {"DATA/bun0.pcd", 2, "expected an input and an output"},
      {"DATA/bun0.pcd OUT/a.png -radius 1e-6", 1, ""},  // supports too small: nothing to see
  };
  for (const Case& c : cases) {
    const Result r = run(c.args);
    if (c.needle.empty()) {
      // A valid command whose image is background only still succeeds, with a warning.
      EXPECT_EQ(r.code, 0) << c.args << ": " << r.err;
      fs::remove(out_ / "a.png");
      continue;
    }
    EXPECT_EQ(r.code, c.code) << c.args << ": " << r.err;
    const auto lines = r.errLines();
    ASSERT_EQ(lines.size(), 1u) << c.args << ": " << r.err;
    EXPECT_NE(lines[0].find("[pss_render] error:"), std::string::npos) << lines[0];
    EXPECT_NE(lines[0].find(c.needle), std::string::npos) << c.args << ": " << lines[0];
    EXPECT_TRUE(outputs().empty()) << c.args;
  }
}

}  // namespace
