// Tests of pss/ellipsoids/covariance_ellipsoid_pipeline.h: estimateCovarianceEllipsoids on plain
// data (seed 8.3.1, math.md section 7): one estimate per sample in the caller's order, the
// orientation by reference normals or propagation, the symmetrised graph it returns, a caller's
// kNN lists, bad input, thread count invariance, and agreement with the PCL adapter.
#include <pss/common/neighbor_graph.h>
#include <pss/ellipsoids/covariance_ellipsoid_estimation.h>
#include <pss/ellipsoids/covariance_ellipsoid_pipeline.h>

#include "ellipsoids/estimate_fixtures.h"
#include "support/ellipsoid_fixtures.h"
#include "support/expect_invalid.h"
#include "support/samplers.h"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace {

using pss::EllipsoidEstimate;
using pss::EllipsoidStatus;
using pss::test::expectInvalid;
using pss::test::normalsOf;
using pss::test::outwardCount;
using pss::test::positionsOf;

// The k nearest neighbours of every position by brute force (self excluded; by distance, then index).
std::vector<std::vector<int>> bruteForceKnn(const std::vector<Eigen::Vector3d>& p, int k) {
  const int n = static_cast<int>(p.size());
  std::vector<std::vector<int>> lists(n);
  for (int i = 0; i < n; ++i) {
    std::vector<std::pair<double, int>> d;
    for (int j = 0; j < n; ++j)
      if (j != i) d.emplace_back((p[j] - p[i]).squaredNorm(), j);
    std::partial_sort(d.begin(), d.begin() + k, d.end());
    for (int a = 0; a < k; ++a) lists[i].push_back(d[a].second);
  }
  return lists;
}

// N_i = kNN(i) union { j : i in kNN(j) }, each list ascending.
std::vector<std::vector<int>> symmetrised(const std::vector<std::vector<int>>& knn) {
  std::vector<std::vector<int>> s = knn;
  for (std::size_t i = 0; i < knn.size(); ++i)
    for (int j : knn[i]) s[j].push_back(static_cast<int>(i));
  for (auto& l : s) {
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
  }
  return s;
}

TEST(EstimateCovarianceEllipsoids, OneEstimatePerSampleOrientedByTheReferenceNormals) {
  const auto cloud = pss::test::sphere(3000, 1.0, 0.0, 5);
  const auto pos = positionsOf(cloud), nrm = normalsOf(cloud);
  const auto est = pss::estimateCovarianceEllipsoids(pos, nrm, 16);
  ASSERT_EQ(est.size(), pos.size());
  for (std::size_t i = 0; i < est.size(); ++i) {
    const auto& e = est[i];
    ASSERT_NE(e.status, EllipsoidStatus::Degenerate) << i;
    EXPECT_EQ(e.ellipsoid.center, pos[i]) << i;  // in the caller's order, centred on its sample
    EXPECT_GT(e.ellipsoid.normal.dot(nrm[i]), 0.99) << i;
    EXPECT_GE(e.neighbors, 16) << i;  // the symmetrised set holds the 16 nearest at least
    EXPECT_GE(e.ellipsoid.a1, e.ellipsoid.a2) << i;
    EXPECT_TRUE(e.ellipsoid.isValid()) << i;
    EXPECT_NEAR(pss::test::handedness(e.ellipsoid), 1.0, 1e-9) << i;
  }
  // A reference that is the exact opposite turns every normal around.
  std::vector<Eigen::Vector3d> inward(nrm.size());
  for (std::size_t i = 0; i < nrm.size(); ++i) inward[i] = -nrm[i];
  EXPECT_EQ(outwardCount(pss::estimateCovarianceEllipsoids(pos, inward, 16)), 0);
}

TEST(EstimateCovarianceEllipsoids, SameAsThePclAdapterBitwise) {
  const auto cloud = pss::test::sphere(3000, 1.0, 0.002, 8);
  const auto xyz = pss::test::positionsOnly(cloud);
  const auto pos = positionsOf(cloud);
  for (bool normals : {true, false}) {
    pcl::PointCloud<pss::PointEllipsoid> out;
    std::vector<EllipsoidStatus> status;
    if (normals) {
      pss::CovarianceEllipsoidEstimation<pcl::PointNormal> est;
      est.setInputCloud(cloud.makeShared());
      est.compute(out);
      status = est.getStatus();
    } else {
      pss::CovarianceEllipsoidEstimation<pcl::PointXYZ> est;
      est.setInputCloud(xyz.makeShared());
      est.compute(out);
      status = est.getStatus();
    }
    const auto ref =
        pss::estimateCovarianceEllipsoids(pos, normals ? normalsOf(cloud) : std::vector<Eigen::Vector3d>(), 16);
    ASSERT_EQ(out.size(), ref.size());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < ref.size(); ++i) {
      ASSERT_EQ(status[i], ref[i].status) << i;
      differ += pss::test::sameBits(out[i], pss::toPointEllipsoid(ref[i].ellipsoid)) ? 0 : 1;
    }
    EXPECT_EQ(differ, 0u) << "normals " << normals;
  }
}

TEST(EstimateCovarianceEllipsoids, PropagationOnlyChoosesTheSigns) {
  const auto pos = positionsOf(pss::test::fibonacciSphere(3000, 1.0));
  pss::CovarianceEllipsoidOptions unoriented;
  unoriented.orient = false;
  const auto raw = pss::estimateCovarianceEllipsoids(pos, {}, 16, unoriented);
  const auto oriented = pss::estimateCovarianceEllipsoids(pos, {}, 16);
  ASSERT_EQ(raw.size(), oriented.size());
  EXPECT_EQ(outwardCount(oriented), int(oriented.size()));  // the top sample points up, the rest follow
  int flipped = 0;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    if (pss::test::sameBits(raw[i], oriented[i])) continue;
    EllipsoidEstimate f = raw[i];
    f.ellipsoid.flip();
    EXPECT_TRUE(pss::test::sameBits(f, oriented[i])) << i;  // the same estimate, flipped
    ++flipped;
  }
  // The eigenvector signs are arbitrary: some must have been turned.
  EXPECT_GT(flipped, 0);
  EXPECT_EQ(flipped, int(raw.size()) - outwardCount(raw));
}

TEST(EstimateCovarianceEllipsoids, GraphOutIsTheSymmetrisedKnnGraphInCallerIndices) {
  const auto pos = positionsOf(pss::test::sphere(800, 1.0, 0.0, 7));
  const int k = 10;
  const auto knn = bruteForceKnn(pos, k);
  const auto expected = symmetrised(knn);
  pss::NeighborGraph graph;
  const auto est = pss::estimateCovarianceEllipsoids(pos, {}, k, {}, nullptr, &graph);
  ASSERT_EQ(graph.size(), pos.size());
  const auto lists = graph.toLists();
  for (std::size_t i = 0; i < pos.size(); ++i) {
    EXPECT_EQ(lists[i], expected[i]) << i;
    EXPECT_EQ(est[i].neighbors, int(expected[i].size())) << i;
  }
  // Without symmetrisation: the kNN lists themselves.
  pss::CovarianceEllipsoidOptions plain;
  plain.symmetrize = false;
  pss::estimateCovarianceEllipsoids(pos, {}, k, plain, nullptr, &graph);
  const auto plain_lists = graph.toLists();
  for (std::size_t i = 0; i < pos.size(); ++i) {
    auto l = knn[i];
    std::sort(l.begin(), l.end());
    EXPECT_EQ(plain_lists[i], l) << i;
  }
}

TEST(EstimateCovarianceEllipsoids, CallersKnnListsAreUsedAsGiven) {
  const auto pos = positionsOf(pss::test::sphere(800, 1.0, 0.0, 7));
  // The exact 16 nearest: the same estimates as with the pipeline's own graph (up to the order
  // of the sums).
  const auto knn16 = bruteForceKnn(pos, 16);
  const auto own = pss::estimateCovarianceEllipsoids(pos, {}, 16);
  const auto given = pss::estimateCovarianceEllipsoids(pos, {}, 16, {}, &knn16);
  ASSERT_EQ(given.size(), own.size());
  for (std::size_t i = 0; i < own.size(); ++i) {
    EXPECT_EQ(given[i].neighbors, own[i].neighbors) << i;
    EXPECT_NEAR(given[i].ellipsoid.a1, own[i].ellipsoid.a1, 1e-12) << i;
    EXPECT_NEAR(given[i].ellipsoid.a3, own[i].ellipsoid.a3, 1e-12) << i;
    EXPECT_GT(given[i].ellipsoid.normal.dot(own[i].ellipsoid.normal), 1 - 1e-12) << i;
  }
  // Lists of 5 with k = 16: the lists decide, not k.
  const auto knn5 = bruteForceKnn(pos, 5);
  const auto expected = symmetrised(knn5);
  pss::NeighborGraph graph;
  const auto est = pss::estimateCovarianceEllipsoids(pos, {}, 16, {}, &knn5, &graph);
  const auto lists = graph.toLists();
  for (std::size_t i = 0; i < pos.size(); ++i) {
    EXPECT_EQ(est[i].neighbors, int(expected[i].size())) << i;
    EXPECT_EQ(lists[i], expected[i]) << i;
  }
}

TEST(EstimateCovarianceEllipsoids, BadInputNamesTheProblem) {
  const auto pos = positionsOf(pss::test::sphere(500, 1.0, 0.0, 3));
  const std::string fn = "estimateCovarianceEllipsoids: ";
  expectInvalid([&] { pss::estimateCovarianceEllipsoids({}, {}, 16); }, fn + "the point set is empty");
  expectInvalid([&] { pss::estimateCovarianceEllipsoids(pos, {}, 2); }, fn + "k = 2 must be at least 3");
  expectInvalid([&] { pss::estimateCovarianceEllipsoids(pos, {}, -1); }, fn + "k = -1");
  expectInvalid([&] { pss::estimateCovarianceEllipsoids(pos, {}, 500); },
                fn + "k = 500 needs more than k points, got 500");
  for (double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    auto p = pos;
    p[7].z() = bad;
    expectInvalid([&] { pss::estimateCovarianceEllipsoids(p, {}, 16); }, fn + "point 7 has a non-finite coordinate");
  }
  const std::vector<Eigen::Vector3d> three(3, Eigen::Vector3d::UnitZ());
  expectInvalid([&] { pss::estimateCovarianceEllipsoids(pos, three, 16); }, fn + "3 normals for 500 points");
  const std::vector<std::vector<int>> two(2, std::vector<int>{0, 1, 2});
  expectInvalid([&] { pss::estimateCovarianceEllipsoids(pos, {}, 16, {}, &two); },
                fn + "2 neighbour lists for 500 points");
}

TEST(EstimateCovarianceEllipsoids, ThreadCountInvarianceBitwise) {
  // 20000 samples: more than one orientation block of 16384.
  const auto pos = positionsOf(pss::test::sphere(20000, 1.0, 0.003, 21));
  pss::CovarianceEllipsoidOptions opt;
  opt.threads = 1;
  const auto ref = pss::estimateCovarianceEllipsoids(pos, {}, 16, opt);
  for (int threads : {2, 3}) {
    opt.threads = threads;
    const auto out = pss::estimateCovarianceEllipsoids(pos, {}, 16, opt);
    ASSERT_EQ(out.size(), ref.size());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < ref.size(); ++i) differ += pss::test::sameBits(out[i], ref[i]) ? 0 : 1;
    EXPECT_EQ(differ, 0u) << threads << " threads";
  }
}

}  // namespace
