// Tests of pss/common/exceptions.h: both exceptions are pcl::PCLException (so PCL users catch
// them where they catch PCL's) and std::exception, carry their message whole at the end of
// what() (PCL puts the empty source location, ": ", before it), and are distinct types.
#include <pss/common/exceptions.h>

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <type_traits>

namespace {

static_assert(std::is_base_of<pcl::PCLException, pss::InvalidInputError>::value, "a PCL exception");
static_assert(std::is_base_of<pcl::PCLException, pss::IOError>::value, "a PCL exception");

template <typename E>
std::string caughtAsPcl(const std::string& message) {
  try {
    throw E(message);
  } catch (const pcl::PCLException& e) {
    return e.what();
  }
  return "";
}

// Whether \a what ends with \a message.
bool endsWith(const std::string& what, const std::string& message) {
  return what.size() >= message.size() && what.compare(what.size() - message.size(), message.size(), message) == 0;
}

TEST(Exceptions, CaughtAsPclExceptionsWithTheirMessage) {
  const std::string m = "meshPointSetSurface: cell_size = 0 must be positive";
  EXPECT_TRUE(endsWith(caughtAsPcl<pss::InvalidInputError>(m), m)) << caughtAsPcl<pss::InvalidInputError>(m);
  const std::string f = "loadCloud: 'x.pcd' does not exist";
  EXPECT_TRUE(endsWith(caughtAsPcl<pss::IOError>(f), f)) << caughtAsPcl<pss::IOError>(f);
  EXPECT_EQ(pss::InvalidInputError(m).detailedMessage(), std::string(pss::InvalidInputError(m).what()));
  EXPECT_LE(std::string(pss::InvalidInputError(m).what()).size(), m.size() + 2);  // nothing else added
  EXPECT_THROW(throw pss::IOError("e"), std::exception);
}

TEST(Exceptions, DistinctTypes) {
  bool io = false, input = false;
  try {
    throw pss::IOError("saveMesh: cannot write");
  } catch (const pss::InvalidInputError&) {
    input = true;
  } catch (const pss::IOError&) {
    io = true;
  }
  EXPECT_TRUE(io);
  EXPECT_FALSE(input);
}

}  // namespace
