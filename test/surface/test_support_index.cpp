// Tests of pss/surface/support_index.h: the candidates of a point are a superset of the samples
// whose support contains it (brute force), for spheres and strongly elongated ellipsoids; and the
// surface's neighbour count equals the brute-force count.
#include <pss/common/exceptions.h>
#include <pss/common/ellipsoid.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/support_index.h>

#include "support/samplers.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <set>

namespace {

using pss::test::Rng;

Eigen::Matrix3d randomRotation(Rng& rng) {
  Eigen::Quaterniond q(rng.normal(), rng.normal(), rng.normal(), rng.normal());
  q.normalize();
  return q.toRotationMatrix();
}

struct Supports {
  std::vector<Eigen::Vector3d> centers, extents;
  std::vector<Eigen::Matrix3d, Eigen::aligned_allocator<Eigen::Matrix3d>> inverse;  // M_i = H_i^{-1}
};

// Random ellipsoids in the unit cube; elongation a1 / a3 up to `elongation`.
Supports randomEllipsoids(int n, double elongation, std::uint64_t seed) {
  Rng rng(seed);
  Supports s;
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d R = randomRotation(rng);
    pss::Ellipsoid e;
    e.center = Eigen::Vector3d(rng.uniform(), rng.uniform(), rng.uniform());
    e.t1 = R.col(0);
    e.t2 = R.col(1);
    e.normal = R.col(2);
    e.a3 = rng.uniform(0.005, 0.02);
    e.a1 = e.a3 * rng.uniform(1.0, elongation);
    e.a2 = e.a3 * rng.uniform(1.0, std::max(1.0, e.a1 / e.a3));
    s.centers.push_back(e.center);
    s.extents.push_back(e.boundingHalfExtent());
    s.inverse.push_back(e.inverseTransform());
  }
  return s;
}

bool inside(const Supports& s, int i, const Eigen::Vector3d& x) {
  return (s.inverse[i] * (x - s.centers[i])).squaredNorm() < 1.0;
}

// Query points: uniform in a box slightly larger than the data, plus points right inside
// supports (near their far tips, where a box-based index is most likely to miss).
std::vector<Eigen::Vector3d> queries(const Supports& s, int n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<Eigen::Vector3d> q;
  for (int i = 0; i < n; ++i) q.emplace_back(rng.uniform(-0.2, 1.2), rng.uniform(-0.2, 1.2), rng.uniform(-0.2, 1.2));
  for (int i = 0; i < n; ++i) {
    const int k = int(rng.uniform() * s.centers.size());
    const Eigen::Vector3d u = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
    const Eigen::Matrix3d H = s.inverse[k].inverse();
    q.push_back(s.centers[k] + H * (u * rng.uniform(0.9, 0.999)));
  }
  return q;
}

void checkSuperset(const Supports& s, const pss::SupportIndex& index, const std::vector<Eigen::Vector3d>& qs,
                   std::size_t* total_true, std::size_t* total_candidates) {
  for (const auto& x : qs) {
    const std::vector<std::int32_t> c = index.candidates(x);
    ASSERT_TRUE(std::is_sorted(c.begin(), c.end()));
    for (std::size_t i = 0; i < s.centers.size(); ++i)
      if (inside(s, int(i), x)) {
        ++*total_true;
        EXPECT_TRUE(std::binary_search(c.begin(), c.end(), std::int32_t(i)))
            << "sample " << i << " contains x but is not a candidate";
      }
    *total_candidates += c.size();
  }
}

TEST(SupportIndex, SpheresCandidatesAreSuperset) {
  Rng rng(1);
  Supports s;
  for (int i = 0; i < 2000; ++i) {
    const double h = rng.uniform(0.02, 0.08);  // per-point radii spread 4x
    s.centers.emplace_back(rng.uniform(), rng.uniform(), rng.uniform());
    s.extents.push_back(Eigen::Vector3d::Constant(h));
    s.inverse.push_back(Eigen::Matrix3d::Identity() / h);
  }
  pss::SupportIndex index;
  index.build(s.centers, s.extents);
  std::size_t hits = 0, cands = 0;
  checkSuperset(s, index, queries(s, 1500, 2), &hits, &cands);
  EXPECT_GT(hits, 3000u);  // the check is not vacuous
}

TEST(SupportIndex, ElongatedEllipsoidsCandidatesAreSuperset) {
  for (double elongation : {1.0, 10.0, 50.0}) {
    const Supports s = randomEllipsoids(1500, elongation, 3 + std::uint64_t(elongation));
    pss::SupportIndex index;
    index.build(s.centers, s.extents);
    std::size_t hits = 0, cands = 0;
    checkSuperset(s, index, queries(s, 1500, 4), &hits, &cands);
    EXPECT_GT(hits, 1500u) << "elongation " << elongation;
    // A useful index: far fewer candidates than samples. The loose grid files a support by its
    // largest box half-extent, so at 50:1 (boxes up to the size of the whole cube, in random
    // directions) a query sees the samples of a 3 x 3 x 3 block of cube-sized cells: the bound
    // there is one half, not one fifth (the price of a one-sort build; see support_index.h).
    const double bound = elongation < 20.0 ? 0.2 : 0.5;
    EXPECT_LT(double(cands) / 3000.0, bound * 1500) << "elongation " << elongation;
  }
}

TEST(SupportIndex, MixedSizesUseSeveralLevels) {
  // Supports from 0.005 to 0.3 (60x): several levels of the loose grid, still a superset, and
  // the stored order is a permutation that keeps every level's samples contiguous.
  Rng rng(7);
  Supports s;
  for (int i = 0; i < 1500; ++i) {
    const double h = 0.005 * std::pow(60.0, rng.uniform());
    s.centers.emplace_back(rng.uniform(), rng.uniform(), rng.uniform());
    s.extents.push_back(Eigen::Vector3d::Constant(h));
    s.inverse.push_back(Eigen::Matrix3d::Identity() / h);
  }
  pss::SupportIndex index;
  index.build(s.centers, s.extents);
  EXPECT_GE(index.levelCount(), 4u);
  EXPECT_GT(index.memoryBytes(), 0u);
  std::vector<std::int32_t> order = index.order();
  std::sort(order.begin(), order.end());
  for (std::size_t i = 0; i < order.size(); ++i) ASSERT_EQ(order[i], std::int32_t(i));
  std::size_t hits = 0, cands = 0;
  checkSuperset(s, index, queries(s, 800, 8), &hits, &cands);
  EXPECT_GT(hits, 800u);
}

TEST(SupportIndex, RangesAscendAndCoverCandidates) {
  const Supports s = randomEllipsoids(800, 5.0, 9);
  pss::SupportIndex index;
  index.build(s.centers, s.extents);
  Rng rng(10);
  for (int t = 0; t < 300; ++t) {
    const Eigen::Vector3d x(rng.uniform(), rng.uniform(), rng.uniform());
    std::uint32_t prev = 0;
    std::size_t count = 0;
    index.forEachRange(x, [&](std::uint32_t a, std::uint32_t b) {
      EXPECT_LE(prev, a);  // ascending, disjoint: sums over a gathered list have a fixed order
      EXPECT_LT(a, b);
      prev = b;
      count += b - a;
    });
    EXPECT_EQ(count, index.candidates(x).size());
  }
}

TEST(SupportIndex, EmptyFarAway) {
  const Supports s = randomEllipsoids(100, 3.0, 11);
  pss::SupportIndex index;
  index.build(s.centers, s.extents);
  EXPECT_TRUE(index.candidates(Eigen::Vector3d(10, 10, 10)).empty());
  EXPECT_TRUE(index.candidates(Eigen::Vector3d(-5, 0.5, 0.5)).empty());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(index.candidates(Eigen::Vector3d(nan, 0.5, 0.5)).empty());
}

TEST(SupportIndex, BadBuildThrows) {
  pss::SupportIndex index;
  EXPECT_THROW(index.build({}, {}), pss::InvalidInputError);
  EXPECT_THROW(index.build({Eigen::Vector3d::Zero()}, {}), pss::InvalidInputError);
  EXPECT_THROW(index.build({Eigen::Vector3d::Zero()}, {Eigen::Vector3d::Zero()}), pss::InvalidInputError);
}

// Through the surface: SurfaceEvaluation::neighbors is the exact number of samples whose
// ellipsoid contains x (r_i(x) < 1), for elongated supports on a curved surface.
TEST(SupportIndex, SurfaceNeighborCountMatchesBruteForce) {
  const double R = 1.0, h = 0.12;
  const auto cloud = pss::test::cylinder(4000, R, -1.0, 1.0, 0.0, 21);
  pss::SurfaceSamples samples;
  samples.mode = pss::SupportMode::Ellipsoid;
  Supports s;
  for (const auto& p : cloud) {
    const Eigen::Vector3d n(p.normal_x, p.normal_y, p.normal_z);
    pss::Ellipsoid e;
    e.center = Eigen::Vector3d(p.x, p.y, p.z);
    e.normal = n;
    e.t1 = Eigen::Vector3d::UnitZ();  // along the axis: elongated 4:1 (math.md section 7)
    e.t2 = n.cross(e.t1);
    e.a1 = 4 * h;
    e.a2 = h;
    e.a3 = 0.5 * h;
    samples.positions.push_back(e.center);
    samples.normals.push_back(n);
    samples.inverse_transforms.push_back(e.inverseTransform());
    s.centers.push_back(e.center);
    s.extents.push_back(e.boundingHalfExtent());
    s.inverse.push_back(e.inverseTransform());
  }
  const pss::PointSetSurface surface(samples);
  Rng rng(22);
  int checked = 0;
  for (int t = 0; t < 400; ++t) {
    const double phi = rng.uniform(0, 2 * M_PI), z = rng.uniform(-1.2, 1.2), rho = R + rng.uniform(-0.6, 0.6) * h;
    const Eigen::Vector3d x(rho * std::cos(phi), rho * std::sin(phi), z);
    int brute = 0;
    for (std::size_t i = 0; i < s.centers.size(); ++i) brute += inside(s, int(i), x) ? 1 : 0;
    const pss::SurfaceEvaluation e = surface.evaluate(x);
    EXPECT_EQ(e.neighbors, brute) << "x = " << x.transpose();
    checked += brute > 0;
  }
  EXPECT_GT(checked, 300);
}

}  // namespace
