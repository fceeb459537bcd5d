// Tests of pss/surface/surface_samples.h: an empty set, the size and the normals flag, and
// the defaults a caller relies on (Global support, radius 0 until set).
#include <pss/surface/surface_samples.h>

#include "support/samplers.h"

#include <gtest/gtest.h>

namespace {

TEST(SurfaceSamples, DefaultsAndCounts) {
  pss::SurfaceSamples s;
  EXPECT_EQ(s.size(), 0u);
  EXPECT_FALSE(s.hasNormals());
  EXPECT_EQ(s.mode, pss::SupportMode::Global);
  EXPECT_EQ(s.radius, 0.0);
  EXPECT_TRUE(s.radii.empty());
  EXPECT_TRUE(s.inverse_transforms.empty());
  s = pss::test::globalSamples(pss::test::planeGrid(0, 1, 0, 1, 0.25), 0.5);
  EXPECT_EQ(s.size(), 25u);
  EXPECT_TRUE(s.hasNormals());
  EXPECT_EQ(s.radius, 0.5);
  s.normals.clear();
  EXPECT_FALSE(s.hasNormals());
  EXPECT_EQ(s.size(), 25u);  // the positions count, not the normals
}

}  // namespace
