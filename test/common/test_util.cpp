// Tests of pss/common/detail/util.h: the OpenMP thread count of an option value, ASCII lower
// case, and "%g" formatting of the values in error messages.
#include <pss/common/detail/util.h>

#include <gtest/gtest.h>

#include <omp.h>

#include <limits>
#include <string>

namespace {

using pss::detail::formatNumber;
using pss::detail::threadCount;
using pss::detail::toLower;

TEST(ThreadCount, PositiveValuesPassThrough) {
  EXPECT_EQ(threadCount(1), 1);
  EXPECT_EQ(threadCount(3), 3);
  EXPECT_EQ(threadCount(64), 64);  // not capped at the machine's cores
}

TEST(ThreadCount, ZeroOrNegativeMeansAllThreads) {
  const int all = omp_get_max_threads();
  ASSERT_GE(all, 1);
  EXPECT_EQ(threadCount(0), all);
  EXPECT_EQ(threadCount(-1), all);
  EXPECT_EQ(threadCount(std::numeric_limits<int>::min()), all);
  // It follows the OpenMP setting (OMP_NUM_THREADS or omp_set_num_threads) at the time of the call.
  omp_set_num_threads(all + 2);
  EXPECT_EQ(threadCount(0), all + 2);
  EXPECT_EQ(threadCount(2), 2);
  omp_set_num_threads(all);
  EXPECT_EQ(threadCount(-5), all);
}

TEST(ToLower, AsciiLetters) {
  EXPECT_EQ(toLower("Poly4"), "poly4");
  EXPECT_EQ(toLower("WENDLAND"), "wendland");
  EXPECT_EQ(toLower("Scan_01.PCD"), "scan_01.pcd");
  EXPECT_EQ(toLower("-Radius_Scale"), "-radius_scale");
  EXPECT_EQ(toLower("already lower 09 -+."), "already lower 09 -+.");
  EXPECT_EQ(toLower(""), "");
}

TEST(ToLower, NonAsciiBytesUnchanged) {
  // UTF-8 "Ä" (C3 84) and Latin-1 bytes above 127: only A-Z change, whatever the locale.
  EXPECT_EQ(toLower("\xC3\x84X"), "\xC3\x84x");
  EXPECT_EQ(toLower(std::string("\xC4\xD6\xDC", 3)), std::string("\xC4\xD6\xDC", 3));
  const std::string with_nul("A\0B", 3);
  EXPECT_EQ(toLower(with_nul), std::string("a\0b", 3));
}

TEST(FormatNumber, AsPrintfG) {
  EXPECT_EQ(formatNumber(0.0), "0");
  EXPECT_EQ(formatNumber(0.5), "0.5");
  EXPECT_EQ(formatNumber(-2.0), "-2");
  EXPECT_EQ(formatNumber(16.0), "16");
  EXPECT_EQ(formatNumber(1.0 / 3.0), "0.333333");  // six significant digits
  EXPECT_EQ(formatNumber(123456.0), "123456");
  EXPECT_EQ(formatNumber(1234567.0), "1.23457e+06");
  EXPECT_EQ(formatNumber(1e-5), "1e-05");
  EXPECT_EQ(formatNumber(0.0001), "0.0001");
  EXPECT_EQ(formatNumber(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(formatNumber(-std::numeric_limits<double>::infinity()), "-inf");
  const std::string nan = formatNumber(std::numeric_limits<double>::quiet_NaN());
  EXPECT_TRUE(nan == "nan" || nan == "-nan") << nan;
  EXPECT_EQ(formatNumber(-1e300), "-1e+300");
}

}  // namespace
