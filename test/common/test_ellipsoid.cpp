// Tests of pss/common/ellipsoid.h: the support ellipsoid H = [t1 t2 n] diag(a1, a2, a3) (seed
// eq. 8.6, 8.14), its inverse M = H^{-1}, the bounding box half-extent sqrt((H H^T)_kk) (math.md
// section 1), validity, the flip of the orientation and the PCL point type round trip.
#include <pss/common/ellipsoid.h>
#include <pss/common/point_types.h>

#include "support/ellipsoid_fixtures.h"
#include "support/samplers.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

namespace {

using pss::Ellipsoid;
using pss::PointEllipsoid;
using pss::test::handedness;
using pss::test::randomEllipsoid;
using pss::test::Rng;

TEST(Ellipsoid, TransformAndInverseTransformAreInverse) {
  Rng rng(1);
  for (int trial = 0; trial < 100; ++trial) {
    const Ellipsoid e = randomEllipsoid(rng);
    const Eigen::Matrix3d h = e.transform(), m = e.inverseTransform();
    EXPECT_LT((h * m - Eigen::Matrix3d::Identity()).norm(), 1e-12) << trial;
    EXPECT_LT((m * h - Eigen::Matrix3d::Identity()).norm(), 1e-12) << trial;
    // H maps the unit axes to the half-axes: H e_1 = a1 t1, H e_2 = a2 t2, H e_3 = a3 n.
    EXPECT_LT((h.col(0) - e.a1 * e.t1).norm(), 1e-15);
    EXPECT_LT((h.col(1) - e.a2 * e.t2).norm(), 1e-15);
    EXPECT_LT((h.col(2) - e.a3 * e.normal).norm(), 1e-15);
    // r(x) = ||M (x - c)|| is 1 at the tips of the half-axes.
    EXPECT_NEAR((m * (e.a2 * e.t2)).norm(), 1.0, 1e-12);
  }
  // Axis-aligned: H = diag(a), M = diag(1/a).
  Ellipsoid e;
  e.a1 = 2.0;
  e.a2 = 0.5;
  e.a3 = 4.0;
  EXPECT_EQ(e.transform(), Eigen::Vector3d(2.0, 0.5, 4.0).asDiagonal().toDenseMatrix());
  EXPECT_EQ(e.inverseTransform(), Eigen::Vector3d(0.5, 2.0, 0.25).asDiagonal().toDenseMatrix());
}

TEST(Ellipsoid, BoundingHalfExtentIsAnalyticAndBoundsTheSurface) {
  Rng rng(2);
  for (int trial = 0; trial < 50; ++trial) {
    const Ellipsoid e = randomEllipsoid(rng);
    const Eigen::Matrix3d h = e.transform();
    const Eigen::Vector3d ext = e.boundingHalfExtent();
    const Eigen::Matrix3d hht = h * h.transpose();
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(ext[k], std::sqrt(hht(k, k)), 1e-12) << trial << " axis " << k;
    // Surface points c + H u, |u| = 1: inside the box, and the box is tight (reached at
    // u = H^T e_k / |H^T e_k|).
    Eigen::Vector3d reach = Eigen::Vector3d::Zero();
    for (int s = 0; s < 2000; ++s) {
      const Eigen::Vector3d u = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
      const Eigen::Vector3d d = h * u;  // x - c
      for (int k = 0; k < 3; ++k) {
        EXPECT_LE(std::abs(d[k]), ext[k] * (1 + 1e-12));
        reach[k] = std::max(reach[k], std::abs(d[k]));
      }
    }
    for (int k = 0; k < 3; ++k) {
      EXPECT_GT(reach[k], 0.95 * ext[k]) << trial << " axis " << k;
      const Eigen::Vector3d u = h.row(k).transpose().normalized();
      EXPECT_NEAR((h * u)[k], ext[k], 1e-12);
    }
  }
  // Axis-aligned frame: the half-axes themselves; swapped frame: permuted.
  Ellipsoid e;
  e.a1 = 3.0;
  e.a2 = 2.0;
  e.a3 = 0.5;
  EXPECT_LT((e.boundingHalfExtent() - Eigen::Vector3d(3.0, 2.0, 0.5)).norm(), 1e-15);
  e.t1 = Eigen::Vector3d::UnitY();
  e.t2 = Eigen::Vector3d::UnitZ();
  e.normal = Eigen::Vector3d::UnitX();
  EXPECT_LT((e.boundingHalfExtent() - Eigen::Vector3d(0.5, 3.0, 2.0)).norm(), 1e-15);
}

TEST(Ellipsoid, IsValidRejectsNonOrthonormalAxesAndNonPositiveHalfAxes) {
  EXPECT_TRUE(Ellipsoid().isValid());
  Rng rng(3);
  const Ellipsoid good = randomEllipsoid(rng);
  ASSERT_TRUE(good.isValid());
  // Within the tolerance of 1e-3: still valid.
  Ellipsoid e = good;
  e.t2 = (good.t2 + 2e-4 * good.t1).normalized();
  EXPECT_TRUE(e.isValid());
  // Non-orthogonal axes.
  e.t2 = (good.t2 + 0.05 * good.t1).normalized();
  EXPECT_FALSE(e.isValid());
  e = good;
  e.normal = (good.normal + 0.05 * good.t2).normalized();
  EXPECT_FALSE(e.isValid());
  e = good;
  e.t1 = good.t2;  // two equal axes
  EXPECT_FALSE(e.isValid());
  // Non-unit axes.
  e = good;
  e.normal = 1.01 * good.normal;
  EXPECT_FALSE(e.isValid());
  e = good;
  e.t1 = Eigen::Vector3d::Zero();
  EXPECT_FALSE(e.isValid());
  // Non-positive or non-finite half-axes, non-finite centre.
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (double bad : {0.0, -1.0, nan, inf}) {
    for (int k = 0; k < 3; ++k) {
      e = good;
      (k == 0 ? e.a1 : k == 1 ? e.a2 : e.a3) = bad;
      EXPECT_FALSE(e.isValid()) << "a" << k + 1 << " = " << bad;
    }
  }
  e = good;
  e.center.y() = nan;
  EXPECT_FALSE(e.isValid());
  // A left-handed frame is orthonormal: valid (flip() is what keeps the handedness).
  e = good;
  e.t2 = -good.t2;
  EXPECT_TRUE(e.isValid());
}

TEST(Ellipsoid, FlipNegatesNormalAndT2AndKeepsTheFrameRightHanded) {
  Rng rng(4);
  for (int trial = 0; trial < 20; ++trial) {
    const Ellipsoid e = randomEllipsoid(rng);
    ASSERT_NEAR(handedness(e), 1.0, 1e-12);
    Ellipsoid f = e;
    f.flip();
    EXPECT_EQ(f.normal, -e.normal);
    EXPECT_EQ(f.t2, -e.t2);
    EXPECT_TRUE(pss::test::isFlipOf(f, e));  // and nothing else changed
    EXPECT_NEAR(handedness(f), 1.0, 1e-12);
    EXPECT_TRUE(f.isValid());
    // The same ellipsoid: H H^T and the normalised distance r(x) unchanged.
    EXPECT_LT((f.transform() * f.transform().transpose() - e.transform() * e.transform().transpose()).norm(), 1e-12);
    const Eigen::Vector3d x(rng.normal(), rng.normal(), rng.normal());
    EXPECT_NEAR((f.inverseTransform() * x).norm(), (e.inverseTransform() * x).norm(), 1e-12);
    f.flip();
    EXPECT_TRUE(pss::test::sameBits(f, e));
  }
}

TEST(Ellipsoid, PointEllipsoidRoundTripReorthonormalises) {
  Rng rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    const Ellipsoid e = randomEllipsoid(rng);
    const PointEllipsoid p = pss::toPointEllipsoid(e);
    // Every field rounded to float; the padding of the PCL point set as PCL does.
    EXPECT_EQ(p.x, static_cast<float>(e.center.x()));
    EXPECT_EQ(p.z, static_cast<float>(e.center.z()));
    EXPECT_EQ(p.normal_y, static_cast<float>(e.normal.y()));
    EXPECT_EQ(p.t1_z, static_cast<float>(e.t1.z()));
    EXPECT_EQ(p.t2_x, static_cast<float>(e.t2.x()));
    EXPECT_EQ(p.a1, static_cast<float>(e.a1));
    EXPECT_EQ(p.a2, static_cast<float>(e.a2));
    EXPECT_EQ(p.a3, static_cast<float>(e.a3));
    EXPECT_EQ(p.data[3], 1.0f);
    EXPECT_EQ(p.data_n[3], 0.0f);
    const Ellipsoid back = pss::toEllipsoid(p);
    // Back to within float precision, and exactly orthonormal and right-handed again.
    EXPECT_LT((back.center - e.center).norm(), 1e-5);
    EXPECT_LT((back.normal - e.normal).norm(), 1e-6);
    EXPECT_LT((back.t1 - e.t1).norm(), 1e-6);
    EXPECT_LT((back.t2 - e.t2).norm(), 1e-6);
    EXPECT_NEAR(back.a1, e.a1, 1e-6 * e.a1);
    EXPECT_NEAR(std::abs(back.normal.norm() - 1.0) + std::abs(back.t1.norm() - 1.0) + std::abs(back.t2.norm() - 1.0),
                0.0, 1e-14);
    EXPECT_LT(std::abs(back.t1.dot(back.normal)) + std::abs(back.t2.dot(back.normal)) + std::abs(back.t1.dot(back.t2)),
              1e-14);
    EXPECT_NEAR(handedness(back), 1.0, 1e-14);
    EXPECT_LT((back.transform() * back.inverseTransform() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
}

TEST(Ellipsoid, ToEllipsoidOrthonormalisesSkewedAxesAndKeepsTheSignOfT2) {
  // Stored axes off by far more than float rounding: n is kept (normalised), t1 is made
  // orthogonal to it, t2 = +-(n x t1) with the sign of the stored t2.
  PointEllipsoid p = pss::toPointEllipsoid(Ellipsoid());
  p.normal_x = 0.0f;
  p.normal_y = 0.0f;
  p.normal_z = 2.0f;  // not unit
  p.t1_x = 1.0f;
  p.t1_y = 0.0f;
  p.t1_z = 0.3f;  // not orthogonal to n
  p.t2_x = 0.1f;
  p.t2_y = 0.9f;
  p.t2_z = 0.0f;
  Ellipsoid e = pss::toEllipsoid(p);
  EXPECT_TRUE(e.isValid());
  EXPECT_LT((e.normal - Eigen::Vector3d::UnitZ()).norm(), 1e-15);
  EXPECT_LT((e.t1 - Eigen::Vector3d::UnitX()).norm(), 1e-15);
  EXPECT_LT((e.t2 - Eigen::Vector3d::UnitY()).norm(), 1e-15);
  EXPECT_NEAR(handedness(e), 1.0, 1e-15);
  p.t2_y = -0.9f;  // a stored left-handed frame stays left-handed
  e = pss::toEllipsoid(p);
  EXPECT_LT((e.t2 + Eigen::Vector3d::UnitY()).norm(), 1e-15);
  EXPECT_NEAR(handedness(e), -1.0, 1e-15);
  // Without a usable normal the axes are copied as stored (and the result is not valid).
  p.normal_z = 0.0f;
  e = pss::toEllipsoid(p);
  EXPECT_EQ(e.normal, Eigen::Vector3d::Zero());
  EXPECT_EQ(e.t1, Eigen::Vector3d(1.0, 0.0, static_cast<double>(0.3f)));
  EXPECT_FALSE(e.isValid());
}

// The fields of the point type (with or without those a flip negates), bit for bit.
std::vector<std::uint32_t> fields(const PointEllipsoid& p, bool flipped_too) {
  std::vector<float> f = {p.x, p.y, p.z, p.t1_x, p.t1_y, p.t1_z, p.a1, p.a2, p.a3};
  if (flipped_too) f.insert(f.end(), {p.normal_x, p.normal_y, p.normal_z, p.t2_x, p.t2_y, p.t2_z});
  std::vector<std::uint32_t> bits(f.size());
  std::memcpy(bits.data(), f.data(), f.size() * sizeof(float));
  return bits;
}

TEST(Ellipsoid, FlipOfThePointTypeMatchesEllipsoidFlip) {
  Rng rng(6);
  const Ellipsoid e = randomEllipsoid(rng);
  const PointEllipsoid p = pss::toPointEllipsoid(e);
  PointEllipsoid q = p;
  pss::flip(q);
  EXPECT_EQ(q.normal_x, -p.normal_x);
  EXPECT_EQ(q.normal_y, -p.normal_y);
  EXPECT_EQ(q.normal_z, -p.normal_z);
  EXPECT_EQ(q.t2_x, -p.t2_x);
  EXPECT_EQ(q.t2_y, -p.t2_y);
  EXPECT_EQ(q.t2_z, -p.t2_z);
  // Everything else untouched.
  EXPECT_EQ(fields(q, false), fields(p, false));
  // The same as flipping the ellipsoid, and right-handed.
  Ellipsoid f = e;
  f.flip();
  EXPECT_TRUE(pss::test::sameBits(pss::toEllipsoid(q), pss::toEllipsoid(pss::toPointEllipsoid(f))));
  EXPECT_NEAR(handedness(pss::toEllipsoid(q)), 1.0, 1e-14);
  pss::flip(q);
  EXPECT_EQ(fields(q, true), fields(p, true));
}

}  // namespace
