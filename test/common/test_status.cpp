// Tests of pss/common/status.h: Ok is zero (a zero-initialised status array means "all ok"),
// every status has its own short lower-case name, and a value out of range is "unknown".
#include <pss/common/status.h>

#include <gtest/gtest.h>

#include <cctype>
#include <set>
#include <string>

namespace {

using pss::PointStatus;

TEST(PointStatus, NamesAreDistinctAndLowerCase) {
  EXPECT_EQ(static_cast<int>(PointStatus::Ok), 0);
  EXPECT_EQ(sizeof(PointStatus), 1u);
  const PointStatus all[] = {PointStatus::Ok,         PointStatus::OutOfDomain,
                             PointStatus::OffCenter,  PointStatus::NoConvergence,
                             PointStatus::Degenerate, PointStatus::InvalidInput};
  std::set<std::string> names;
  for (PointStatus s : all) {
    const std::string n = pss::toString(s);
    EXPECT_FALSE(n.empty());
    EXPECT_NE(n, "unknown");
    for (char c : n) EXPECT_TRUE(std::islower(static_cast<unsigned char>(c)) || c == ' ') << n;
    names.insert(n);
  }
  EXPECT_EQ(names.size(), 6u);
  EXPECT_STREQ(pss::toString(PointStatus::Ok), "ok");
  EXPECT_STREQ(pss::toString(PointStatus::OffCenter), "off center");
  EXPECT_STREQ(pss::toString(static_cast<PointStatus>(200)), "unknown");
}

}  // namespace
