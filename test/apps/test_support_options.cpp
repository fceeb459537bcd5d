// Tests of the tools' shared option block (apps/tool_support.h OptionParser, apps/support_options.h
// SurfaceSettings): scanning order, values that look like negative numbers, usage errors, and the
// support request each point type gets.
#include "support_options.h"
#include "tool_support.h"

#include <pss/common/point_types.h>

#include <pcl/point_types.h>

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace {

using pss::tools::OptionParser;
using pss::tools::SurfaceSettings;
using pss::tools::UsageError;

/** argv of "tool" + the words of \a line. */
struct Argv {
  explicit Argv(const std::vector<std::string>& words) : words_(words) {
    ptrs_.push_back(const_cast<char*>("tool"));
    for (auto& w : words_) ptrs_.push_back(w.data());
  }
  int argc() const { return static_cast<int>(ptrs_.size()); }
  char** argv() { return ptrs_.data(); }

private:
  std::vector<std::string> words_;
  std::vector<char*> ptrs_;
};

std::string usageError(OptionParser& parser, const std::vector<std::string>& words) {
  Argv a(words);
  bool help = false;
  try {
    parser.parse(a.argc(), a.argv(), help);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

TEST(OptionParser, FlagsValuesAndFilesInOrder) {
  OptionParser parser("tool");
  bool flag = false;
  std::vector<std::string> seen;
  parser.flag("-f", [&] { flag = true; });
  parser.value("-x", [&](const std::string& o, const std::string& v) { seen.push_back(o + "=" + v); });
  Argv a({"in.pcd", "-x", "-1.5", "-f", "-.5", "out.pcd", "-x", "2"});
  bool help = true;
  const std::vector<std::string> files = parser.parse(a.argc(), a.argv(), help);
  EXPECT_FALSE(help);
  EXPECT_TRUE(flag);
  EXPECT_EQ(seen, (std::vector<std::string>{"-x=-1.5", "-x=2"}));
  EXPECT_EQ(files, (std::vector<std::string>{"in.pcd", "-.5", "out.pcd"}));
}

TEST(OptionParser, HelpAndUsageErrors) {
  OptionParser parser("tool");
  parser.value("-x", [](const std::string&, const std::string&) {});
  for (const char* h : {"-h", "--help", "-help"}) {
    Argv a({"-x", "1", h, "-unknown"});
    bool help = false;
    parser.parse(a.argc(), a.argv(), help);
    EXPECT_TRUE(help) << h;
  }
  EXPECT_EQ(usageError(parser, {"-y"}), "unknown option '-y' (see tool -h)");
  EXPECT_EQ(usageError(parser, {"a", "-x"}), "option -x needs a value");
  try {
    parser.requireInputAndOutput({"a"});
    ADD_FAILURE();
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "expected an input and an output file, got 1 file argument (see tool -h)");
  }
  EXPECT_NO_THROW(parser.requireInputAndOutput({"a", "b"}));
}

TEST(SurfaceSettings, ParsesTheSharedOptionsWithLibraryDefaults) {
  SurfaceSettings s;
  EXPECT_EQ(s.k, pss::tools::kDefaultK);
  EXPECT_EQ(s.support.radius_scale, pss::SupportOptions().radius_scale);
  EXPECT_EQ(s.surface.off_center_epsilon, pss::SurfaceOptions().off_center_epsilon);
  OptionParser parser("tool");
  s.addTo(parser);
  Argv a({"-k", "8", "-radius_scale", "2", "-normals", "oriented", "-kernel", "gaussian", "-eps", "0.3",
          "-no_off_center", "-threads", "3"});
  bool help = false;
  parser.parse(a.argc(), a.argv(), help);
  EXPECT_EQ(s.k, 8);
  EXPECT_TRUE(s.k_given);
  EXPECT_EQ(s.support.radius_scale, 2.0);
  EXPECT_EQ(s.surface.normal_method, pss::NormalMethod::OrientedAverage);
  EXPECT_EQ(s.surface.kernel, pss::Kernel::Gaussian);
  EXPECT_EQ(s.surface.off_center_epsilon, 0.3);
  EXPECT_FALSE(s.surface.off_center_limit);
  EXPECT_EQ(s.threads, 3);
  EXPECT_EQ(s.threadCount(), 3);
  EXPECT_TRUE(s.needsInputNormals());
}

TEST(SurfaceSettings, UsageErrors) {
  SurfaceSettings s;
  OptionParser parser("tool");
  s.addTo(parser, true);
  EXPECT_EQ(usageError(parser, {"-k", "2"}), "option -k: 2 must be at least 3");
  EXPECT_EQ(usageError(parser, {"-radius", "-1"}), "option -radius: -1 must be positive");
  EXPECT_EQ(usageError(parser, {"-radius_scale", "x"}), "option -radius_scale: 'x' is not a number");
  EXPECT_EQ(usageError(parser, {"-eps", "1"}), "option -eps: 1 must be in [0, 1)");
  EXPECT_EQ(usageError(parser, {"-threads", "0"}), "option -threads: 0 must be at least 1");
  EXPECT_EQ(usageError(parser, {"-kernel", "box"}), "option -kernel: unknown value 'box'");
  EXPECT_NE(usageError(parser, {"-normals", "covariance"}).find("no consistent sign"), std::string::npos);
  SurfaceSettings both;
  both.radius = 0.1;
  both.k_given = true;
  EXPECT_THROW(both.check(), UsageError);
}

TEST(SurfaceSettings, SupportRequestPerPointType) {
  SurfaceSettings s;  // neither -radius nor -k
  EXPECT_TRUE(s.ownSupport<pss::PointEllipsoid>());
  EXPECT_FALSE(s.ownSupport<pcl::PointXYZ>());
  pss::SupportSetup own = s.setup<pss::PointRadius>();
  EXPECT_EQ(own.k, 0);
  EXPECT_TRUE(pss::usesOwnSupports<pss::PointRadius>(own));
  // Without own supports: radii chosen from the data (k = 0, select_scale), with -kernel.
  s.surface.kernel = pss::Kernel::Wendland;
  const pss::SupportSetup chosen = s.setup<pcl::PointNormal>();
  EXPECT_EQ(chosen.k, 0);
  EXPECT_EQ(chosen.radius, 0.0);
  EXPECT_TRUE(chosen.options.select_scale);
  EXPECT_EQ(chosen.options.scale.kernel, pss::Kernel::Wendland);
  EXPECT_FALSE(chosen.options.use_point_supports);
  EXPECT_TRUE(s.selectsScale<pcl::PointNormal>());
  // A tool that keeps the default k (pss_resample).
  s.select_scale = false;
  pss::SupportSetup knn = s.setup<pcl::PointNormal>();
  EXPECT_EQ(knn.k, pss::tools::kDefaultK);
  EXPECT_FALSE(knn.options.select_scale);
  EXPECT_FALSE(knn.options.use_point_supports);
  s.select_scale = true;
  s.k = 5;
  s.k_given = true;
  EXPECT_FALSE(s.ownSupport<pss::PointRadius>());
  EXPECT_EQ(s.setup<pss::PointRadius>().k, 5);
  s.k_given = false;
  s.radius = 0.2;
  const pss::SupportSetup r = s.setup<pss::PointEllipsoid>();
  EXPECT_EQ(r.radius, 0.2);
  EXPECT_EQ(r.k, 0);
  EXPECT_FALSE(pss::usesOwnSupports<pss::PointEllipsoid>(r));
}

TEST(SurfaceSettings, FiniteCountAndKChecks) {
  pcl::PointCloud<pcl::PointXYZ> c;
  for (int i = 0; i < 5; ++i) c.push_back(pcl::PointXYZ(float(i), 0, 0));
  c.push_back(pcl::PointXYZ(std::nanf(""), 0, 0));
  EXPECT_EQ(pss::tools::countFinite(c, "c.pcd"), 5u);
  SurfaceSettings s;
  try {
    s.checkK<pcl::PointXYZ>(5, "c.pcd");
    ADD_FAILURE();
  } catch (const pss::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("'c.pcd' has only 5 finite points; choosing the radii from the data needs at least 13 (pass -k or -radius)"),
              std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(s.checkK<pcl::PointXYZ>(13, "c.pcd"));
  s.select_scale = false;  // the default k
  try {
    s.checkK<pcl::PointXYZ>(5, "c.pcd");
    ADD_FAILURE();
  } catch (const pss::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("'c.pcd' has only 5 finite points; -k 16 (the default) needs at least 17"),
              std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW(s.checkK<pss::PointRadius>(5, "c.pcd"));  // own supports
  pcl::PointCloud<pcl::PointXYZ> nan(2, 1, pcl::PointXYZ(std::nanf(""), 0, 0));
  EXPECT_THROW(pss::tools::countFinite(nan, "n.pcd"), pss::InvalidInputError);
}

}  // namespace
