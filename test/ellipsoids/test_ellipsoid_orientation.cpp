// Tests of pss/ellipsoids/ellipsoid_orientation.h: orientEllipsoidNormals (by reference normals)
// and propagateEllipsoidOrientation (Hoppe et al. 1992 over the symmetrised graph, the highest
// sample of each component pointing up; math.md section 2). A flip negates n and t2, so that
// the frame stays right-handed.
#include <pss/ellipsoids/covariance_ellipsoid_pipeline.h>
#include <pss/ellipsoids/ellipsoid_orientation.h>

#include "ellipsoids/estimate_fixtures.h"
#include "support/ellipsoid_fixtures.h"
#include "support/samplers.h"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cmath>
#include <limits>
#include <vector>

namespace {

using pss::EllipsoidEstimate;
using pss::EllipsoidStatus;
using pss::test::handedness;
using pss::test::outwardCount;
using pss::test::positionsOf;
using pss::test::sameBits;

// Estimates with random right-handed frames, status Ok.
std::vector<EllipsoidEstimate> randomEstimates(int n, std::uint64_t seed) {
  pss::test::Rng rng(seed);
  std::vector<EllipsoidEstimate> est(n);
  for (auto& e : est) {
    e.ellipsoid = pss::test::randomEllipsoid(rng);
    e.status = EllipsoidStatus::Ok;
    e.neighbors = 16;
  }
  return est;
}

// The estimates of \a pos without orientation, and their symmetrised graph in the same indices.
std::vector<EllipsoidEstimate> unoriented(const std::vector<Eigen::Vector3d>& pos, pss::NeighborGraph& graph) {
  pss::CovarianceEllipsoidOptions opt;
  opt.orient = false;
  return pss::estimateCovarianceEllipsoids(pos, {}, 16, opt, nullptr, &graph);
}

TEST(OrientEllipsoidNormals, FlipsOnlyTheEstimatesThatDisagree) {
  const auto before = randomEstimates(6, 1);
  auto est = before;
  est[3].status = EllipsoidStatus::Degenerate;
  const Eigen::Vector3d tilt(0.3, -0.2, 0.1);
  // Agrees (tilted), disagrees (tilted), zero, disagrees but degenerate, disagrees exactly; the
  // sixth estimate has no reference.
  const std::vector<Eigen::Vector3d> reference = {before[0].ellipsoid.normal + tilt, -before[1].ellipsoid.normal + tilt,
                                                  Eigen::Vector3d::Zero(), -before[3].ellipsoid.normal,
                                                  -before[4].ellipsoid.normal};
  orientEllipsoidNormals(est, reference);
  for (int i : {0, 2, 5}) EXPECT_TRUE(sameBits(est[i].ellipsoid, before[i].ellipsoid)) << i;
  EXPECT_TRUE(sameBits(est[3].ellipsoid, before[3].ellipsoid));  // degenerate: skipped
  for (int i : {1, 4}) {
    const auto& e = est[i].ellipsoid;
    const auto& b = before[i].ellipsoid;
    EXPECT_TRUE(pss::test::isFlipOf(e, b)) << i;
    EXPECT_NEAR(handedness(e), 1.0, 1e-12) << i;
    EXPECT_GT(e.normal.dot(reference[i]), 0.0) << i;
  }
  // Idempotent: a second pass changes nothing.
  const auto once = est;
  orientEllipsoidNormals(est, reference);
  for (std::size_t i = 0; i < est.size(); ++i) EXPECT_TRUE(sameBits(est[i], once[i])) << i;
}

TEST(PropagateEllipsoidOrientation, SphereComesOutOutward) {
  const auto pos = positionsOf(pss::test::fibonacciSphere(3000, 1.0));
  pss::NeighborGraph graph;
  auto est = unoriented(pos, graph);
  const auto before = est;
  ASSERT_LT(outwardCount(est), int(est.size()));  // the eigenvector signs are arbitrary
  pss::propagateEllipsoidOrientation(est, pos, graph);
  EXPECT_EQ(outwardCount(est), int(est.size()));
  for (std::size_t i = 0; i < est.size(); ++i) {
    EXPECT_EQ(est[i].ellipsoid.t1, before[i].ellipsoid.t1);
    EXPECT_EQ(est[i].ellipsoid.a1, before[i].ellipsoid.a1);
    EXPECT_NEAR(handedness(est[i].ellipsoid), 1.0, 1e-9);
  }
}

TEST(PropagateEllipsoidOrientation, ConsistentAcrossBlocksAndAsThePipeline) {
  // 40000 samples: the blocks of 16384 are joined; a torus is not simply connected, so a sign
  // error would show as a seam. Its highest sample is on the outer side of the tube (n_z > 0).
  const auto pos = positionsOf(pss::test::torus(40000, 1.0, 0.35, 0.0, 9));
  pss::NeighborGraph graph;
  auto est = unoriented(pos, graph);
  pss::propagateEllipsoidOrientation(est, pos, graph);
  int outward = 0;
  for (const auto& e : est) {
    const Eigen::Vector3d& x = e.ellipsoid.center;
    const Eigen::Vector3d c = Eigen::Vector3d(x.x(), x.y(), 0).normalized();  // tube centre
    outward += (x - c).dot(e.ellipsoid.normal) > 0 ? 1 : 0;
  }
  EXPECT_EQ(outward, int(est.size()));
  // The same signs as the pipeline's own propagation (in its Morton working order).
  const auto piped = pss::estimateCovarianceEllipsoids(pos, {}, 16);
  int disagree = 0;
  for (std::size_t i = 0; i < est.size(); ++i) disagree += est[i].ellipsoid.normal.dot(piped[i].ellipsoid.normal) < 0;
  EXPECT_EQ(disagree, 0);
}

TEST(PropagateEllipsoidOrientation, EachComponentIsSeededOnItsOwn) {
  // Two spheres far apart: two components of the graph, each turned outward about its centre.
  const Eigen::Vector3d c(10, 0, -3);
  auto pos = positionsOf(pss::test::fibonacciSphere(1500, 1.0));
  const auto other = positionsOf(pss::test::fibonacciSphere(1500, 0.5));
  for (const auto& p : other) pos.push_back(p + c);
  pss::NeighborGraph graph;
  auto est = unoriented(pos, graph);
  pss::propagateEllipsoidOrientation(est, pos, graph);
  const std::vector<EllipsoidEstimate> first(est.begin(), est.begin() + 1500), second(est.begin() + 1500, est.end());
  EXPECT_EQ(outwardCount(first), 1500);
  EXPECT_EQ(outwardCount(second, c), 1500);
}

TEST(PropagateEllipsoidOrientation, DegenerateSamplesAreSkipped) {
  const auto pos = positionsOf(pss::test::fibonacciSphere(2000, 1.0));
  pss::NeighborGraph graph;
  auto est = unoriented(pos, graph);
  // Degenerate estimates carry no usable normal (here NaN, and one wrong on purpose).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  est[17].status = EllipsoidStatus::Degenerate;
  est[17].ellipsoid.normal = Eigen::Vector3d(nan, nan, nan);
  est[900].status = EllipsoidStatus::Degenerate;
  est[900].ellipsoid.normal = -pos[900];
  const auto before = est;
  pss::propagateEllipsoidOrientation(est, pos, graph);
  EXPECT_TRUE(sameBits(est[900], before[900]));
  EXPECT_TRUE(std::isnan(est[17].ellipsoid.normal.x()));
  EXPECT_EQ(outwardCount(est), int(est.size()) - 2);  // every other one outward
}

}  // namespace
