// Tests of pss/common/large_buffer.h: the allocator of the large scratch arrays.
#include <pss/common/large_buffer.h>

#include <gtest/gtest.h>

#include <cstdint>
#include <numeric>

namespace {

TEST(LargeVector, BehavesAsAVectorOnBothSidesOfTheMappingThreshold) {
  // 1000 ints go through operator new; 3 Mi ints (12 MiB) are mapped with huge-page advice.
  for (std::size_t n : {std::size_t(1000), std::size_t(3) << 20}) {
    pss::LargeVector<int> v(n);
    for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(v[i], 0) << "not value-initialised at " << i;
    std::iota(v.begin(), v.end(), 0);
    pss::LargeVector<int> copy = v;
    EXPECT_EQ(copy, v);
    copy.resize(2 * n, 7);  // reallocation across the threshold keeps the contents
    for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(copy[i], static_cast<int>(i));
    EXPECT_EQ(copy[2 * n - 1], 7);
    copy.clear();
    copy.shrink_to_fit();
    EXPECT_EQ(v.back(), static_cast<int>(n - 1));
  }
  // Wide elements and alignment of the mapped block.
  pss::LargeVector<double> d(std::size_t(1) << 18, 1.5);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(d.data()) % alignof(double), 0u);
  EXPECT_DOUBLE_EQ(std::accumulate(d.begin(), d.end(), 0.0), 1.5 * (1 << 18));
}

}  // namespace
