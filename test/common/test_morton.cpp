// Tests of pss/common/morton.h: bit spreading, encode/decode round trip, key clamping and
// non-finite inputs, and the ordering properties the spatial working order relies on.
#include <pss/common/morton.h>

#include "support/samplers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

namespace {

TEST(Morton, SpreadAndCompactAreInverse) {
  EXPECT_EQ(pss::spreadBits21(0), 0u);
  EXPECT_EQ(pss::spreadBits21(1), 1u);
  EXPECT_EQ(pss::spreadBits21(2), 8u);
  EXPECT_EQ(pss::spreadBits21(3), 9u);
  EXPECT_EQ(pss::spreadBits21(0x1fffff), 0x1249249249249249ULL);
  EXPECT_EQ(pss::spreadBits21(0x200000), 0u);  // only 21 bits are kept
  pss::test::Rng rng(1);
  for (int t = 0; t < 10000; ++t) {
    const std::uint64_t v = static_cast<std::uint64_t>(rng.uniform(0, 2097152.0)) & 0x1fffff;
    ASSERT_EQ(pss::compactBits21(pss::spreadBits21(v)), v);
  }
}

TEST(Morton, EncodeDecodeRoundTrip) {
  EXPECT_EQ(pss::mortonEncode(1, 0, 0), 1u);
  EXPECT_EQ(pss::mortonEncode(0, 1, 0), 2u);
  EXPECT_EQ(pss::mortonEncode(0, 0, 1), 4u);
  EXPECT_EQ(pss::mortonEncode(1, 1, 1), 7u);
  EXPECT_EQ(pss::mortonEncode(2, 0, 0), 8u);
  pss::test::Rng rng(2);
  for (int t = 0; t < 10000; ++t) {
    const std::uint64_t i = static_cast<std::uint64_t>(rng.uniform(0, 2097152.0)) & 0x1fffff;
    const std::uint64_t j = static_cast<std::uint64_t>(rng.uniform(0, 2097152.0)) & 0x1fffff;
    const std::uint64_t k = static_cast<std::uint64_t>(rng.uniform(0, 2097152.0)) & 0x1fffff;
    const std::uint64_t key = pss::mortonEncode(i, j, k);
    ASSERT_EQ(pss::mortonDecode(key, 0), i);
    ASSERT_EQ(pss::mortonDecode(key, 1), j);
    ASSERT_EQ(pss::mortonDecode(key, 2), k);
  }
  // Coordinates are taken modulo 2^21.
  EXPECT_EQ(pss::mortonEncode(0x200001, 0, 0), pss::mortonEncode(1, 0, 0));
}

TEST(Morton, KeyOfACell) {
  const Eigen::Vector3d lo(-1, -1, -1);
  EXPECT_EQ(pss::mortonKey(Eigen::Vector3d(-1, -1, -1), lo, 0.5), 0u);
  EXPECT_EQ(pss::mortonKey(Eigen::Vector3d(-0.4, -1, -1), lo, 0.5), pss::mortonEncode(1, 0, 0));
  EXPECT_EQ(pss::mortonKey(Eigen::Vector3d(0.1, 0.6, -0.9), lo, 0.5), pss::mortonEncode(2, 3, 0));
}

TEST(Morton, KeyClampsAndMapsNonFiniteLast) {
  const Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  const std::uint64_t top = pss::mortonEncode(2097151, 2097151, 2097151);
  // Below the corner: cell 0; far beyond 2^21 cells: the last cell, per axis.
  EXPECT_EQ(pss::mortonKey(Eigen::Vector3d(-5, -5, -5), lo, 1.0), 0u);
  EXPECT_EQ(pss::mortonKey(Eigen::Vector3d(1e30, 1e30, 1e30), lo, 1.0), top);
  EXPECT_EQ(pss::mortonKey(Eigen::Vector3d(1e30, -3, 2), lo, 1.0), pss::mortonEncode(2097151, 0, 2));
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const std::uint64_t last = ~std::uint64_t(0);
  EXPECT_EQ(pss::mortonKey(Eigen::Vector3d(nan, 0, 0), lo, 1.0), last);
  EXPECT_EQ(pss::mortonKey(Eigen::Vector3d(0, inf, 0), lo, 1.0), last);
  EXPECT_EQ(pss::mortonKey(Eigen::Vector3d(0, 0, 0), lo, 0.0), last);   // no cell
  EXPECT_EQ(pss::mortonKey(Eigen::Vector3d(0, 0, 0), lo, nan), last);
  EXPECT_GT(last, top);  // non-finite samples sort after every finite one
}

TEST(Morton, OrderProperties) {
  // Within one coarse block (2^m cells per axis) the keys are a contiguous range, and the
  // block's key is the key of its fine cells shifted by 3m: what the grid kNN relies on.
  const int m = 3;
  for (std::uint64_t bx = 0; bx < 3; ++bx)
    for (std::uint64_t by = 0; by < 3; ++by) {
      const std::uint64_t block = pss::mortonEncode(bx, by, 1);
      for (std::uint64_t i = 0; i < 8; ++i)
        for (std::uint64_t j = 0; j < 8; ++j)
          for (std::uint64_t k = 0; k < 8; ++k) {
            const std::uint64_t key = pss::mortonEncode(bx * 8 + i, by * 8 + j, 8 + k);
            ASSERT_EQ(key >> (3 * m), block);
          }
    }
  // Monotone along each axis: a larger coordinate, the others fixed, gives a larger key.
  pss::test::Rng rng(3);
  for (int t = 0; t < 5000; ++t) {
    std::uint64_t c[3];
    for (auto& v : c) v = static_cast<std::uint64_t>(rng.uniform(0, 1000.0));
    const int axis = t % 3;
    std::uint64_t d[3] = {c[0], c[1], c[2]};
    d[axis] += 1 + static_cast<std::uint64_t>(rng.uniform(0, 50.0));
    ASSERT_LT(pss::mortonEncode(c[0], c[1], c[2]), pss::mortonEncode(d[0], d[1], d[2]));
  }
}

}  // namespace
