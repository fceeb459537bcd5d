// Tests of pss/common/normal_orientation.h: the MST propagation (Prim in Morton blocks, Kruskal
// join) on randomly flipped normals, its seeds, components, unusable samples, thread-count
// independence; and the flip of the ellipsoid types (pss/common/ellipsoid.h).
#include <pss/common/ellipsoid.h>
#include <pss/common/neighbor_graph.h>
#include <pss/common/normal_orientation.h>
#include <pss/common/point_types.h>

#include "support/samplers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <queue>
#include <tuple>
#include <vector>

namespace {

using pss::LargeVector;
using pss::test::Rng;

// Samples in Morton order with their true normals and randomly flipped copies.
struct Case {
  pss::MortonOrder mo;
  LargeVector<Eigen::Vector3d> truth, normals;
  LargeVector<char> usable;
  pss::SymmetricNeighborGraph graph;
};

Case makeCase(const std::vector<Eigen::Vector3d>& p, const std::vector<Eigen::Vector3d>& n, int k, std::uint64_t seed) {
  Case c;
  c.mo = pss::mortonOrder(p);
  Rng rng(seed);
  for (std::size_t w = 0; w < p.size(); ++w) {
    c.truth.push_back(n[c.mo.order[w]]);
    c.normals.push_back(rng.uniform() < 0.5 ? -c.truth.back() : c.truth.back());
  }
  c.usable.assign(p.size(), 1);
  c.graph = pss::symmetricNeighborGraph(pss::kNearestNeighborGraph(c.mo, k), true, true);
  return c;
}

Case sphereCase(int n, std::uint64_t seed, Eigen::Vector3d offset = Eigen::Vector3d::Zero()) {
  std::vector<Eigen::Vector3d> p, nn;
  for (const auto& q : pss::test::sphere(n, 1.0, 0.0, seed)) {
    p.emplace_back(Eigen::Vector3d(q.x, q.y, q.z) + offset);
    nn.emplace_back(q.normal_x, q.normal_y, q.normal_z);
  }
  return makeCase(p, nn, 10, seed + 100);
}

std::size_t disagreeing(const Case& c, double sign) {
  std::size_t w = 0;
  for (std::size_t i = 0; i < c.normals.size(); ++i)
    if (c.usable[i] && sign * c.normals[i].dot(c.truth[i]) <= 0.0) ++w;
  return w;
}

TEST(PropagateNormalOrientation, SphereOutwardFromTheFarthestSample) {
  Case c = sphereCase(5000, 1);
  pss::NormalOrientationOptions o;
  o.seed = pss::OrientationSeed::FarthestFromCentroid;
  const LargeVector<Eigen::Vector3d> before = c.normals;
  const pss::NormalOrientationResult r = pss::propagateNormalOrientation(c.normals, c.usable, c.mo.sorted, c.graph, o);
  EXPECT_EQ(disagreeing(c, 1.0), 0u);
  EXPECT_EQ(r.components, 1u);
  ASSERT_EQ(r.flipped.size(), c.normals.size());
  for (std::size_t i = 0; i < before.size(); ++i) EXPECT_EQ(r.flipped[i] != 0, before[i].dot(c.normals[i]) < 0.0) << i;
}

TEST(PropagateNormalOrientation, MaxZAndViewpointSeeds) {
  // An open patch z = 0.1 (x^2 + y^2), normals up; MaxZ points the highest sample up, a
  // viewpoint below turns the whole patch down.
  std::vector<Eigen::Vector3d> p, n;
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      const double x = -1 + i / 30.0, y = -1 + j / 30.0;
      p.emplace_back(x, y, 0.1 * (x * x + y * y));
      n.push_back(Eigen::Vector3d(-0.2 * x, -0.2 * y, 1.0).normalized());
    }
  for (int mode = 0; mode < 2; ++mode) {
    Case c = makeCase(p, n, 8, 3 + mode);
    pss::NormalOrientationOptions o;
    o.seed = mode == 0 ? pss::OrientationSeed::MaxZ : pss::OrientationSeed::Viewpoint;
    o.viewpoint = Eigen::Vector3d(0, 0, -5);
    pss::propagateNormalOrientation(c.normals, c.usable, c.mo.sorted, c.graph, o);
    EXPECT_EQ(disagreeing(c, mode == 0 ? 1.0 : -1.0), 0u) << "mode " << mode;
  }
}

TEST(PropagateNormalOrientation, ComponentsAreSeededOnTheirOwn) {
  // Two spheres far apart: two components, both outward.
  std::vector<Eigen::Vector3d> p, n;
  for (int s = 0; s < 2; ++s)
    for (const auto& q : pss::test::sphere(2000, 1.0, 0.0, 20 + s)) {
      p.emplace_back(q.x + 10.0 * s, q.y, q.z);
      n.emplace_back(q.normal_x, q.normal_y, q.normal_z);
    }
  Case c = makeCase(p, n, 10, 7);
  pss::NormalOrientationOptions o;
  o.seed = pss::OrientationSeed::FarthestFromCentroid;
  const auto r = pss::propagateNormalOrientation(c.normals, c.usable, c.mo.sorted, c.graph, o);
  EXPECT_EQ(r.components, 2u);
  EXPECT_EQ(disagreeing(c, 1.0), 0u);
}

TEST(PropagateNormalOrientation, ManyBlocksAndAnyThreadCount) {
  // 40000 samples: three blocks of the order, joined by Kruskal.
  const Case ref = sphereCase(40000, 5);
  std::vector<char> first;
  for (int threads : {1, 2, 3}) {
    Case c = ref;
    pss::NormalOrientationOptions o;
    o.seed = pss::OrientationSeed::FarthestFromCentroid;
    o.threads = threads;
    const auto r = pss::propagateNormalOrientation(c.normals, c.usable, c.mo.sorted, c.graph, o);
    EXPECT_EQ(disagreeing(c, 1.0), 0u) << threads;
    EXPECT_EQ(r.components, 1u);
    if (first.empty()) first = r.flipped;
    EXPECT_EQ(r.flipped, first) << threads << " threads";
  }
}

TEST(PropagateNormalOrientation, UnusableSamplesAreLeftAlone) {
  Case c = sphereCase(3000, 8);
  for (std::size_t i = 0; i < c.usable.size(); i += 7) c.usable[i] = 0;
  const LargeVector<Eigen::Vector3d> before = c.normals;
  pss::NormalOrientationOptions o;
  o.seed = pss::OrientationSeed::FarthestFromCentroid;
  const auto r = pss::propagateNormalOrientation(c.normals, c.usable, c.mo.sorted, c.graph, o);
  for (std::size_t i = 0; i < c.usable.size(); i += 7) {
    EXPECT_EQ(c.normals[i], before[i]);
    EXPECT_EQ(r.flipped[i], 0);
  }
  EXPECT_EQ(disagreeing(c, 1.0), 0u);
}

TEST(PropagateNormalOrientation, OverCompressedLists) {
  Case c = sphereCase(4000, 9);
  const pss::NeighborGraph lists = pss::symmetrizeNeighborGraph(pss::kNearestNeighborGraph(c.mo, 10));
  pss::NormalOrientationOptions o;
  o.seed = pss::OrientationSeed::FarthestFromCentroid;
  const auto r = pss::propagateNormalOrientation(c.normals, c.usable, c.mo.sorted, lists, o);
  EXPECT_EQ(r.components, 1u);
  EXPECT_EQ(disagreeing(c, 1.0), 0u);
}

// Serial Prim over the whole graph with exact costs from the highest sample (pointing up):
// the minimum spanning tree the blocks and the Kruskal join must reproduce with exact costs.
LargeVector<Eigen::Vector3d> serialPrim(LargeVector<Eigen::Vector3d> u, const LargeVector<Eigen::Vector3d>& p,
                                        const pss::SymmetricNeighborGraph& g) {
  const int n = static_cast<int>(u.size());
  int seed = 0;
  for (int i = 1; i < n; ++i)
    if (p[i].z() > p[seed].z()) seed = i;
  if (u[seed].z() < 0) u[seed] = -u[seed];
  using Item = std::tuple<double, int, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  std::vector<char> done(n, 0);
  queue.emplace(0.0, seed, -1);
  while (!queue.empty()) {
    const auto [w, v, parent] = queue.top();
    queue.pop();
    if (done[v]) continue;
    done[v] = 1;
    if (parent >= 0 && u[parent].dot(u[v]) < 0.0) u[v] = -u[v];
    g.forEach(v, [&](int x) {
      if (!done[x]) queue.emplace(1.0 - std::abs(u[v].dot(u[x])), x, v);
    });
  }
  return u;
}

TEST(PropagateNormalOrientation, ExactCostsGiveTheMinimumSpanningTreeAcrossBlocks) {
  // Normals so noisy that different trees give different signs: only the exact minimum
  // spanning tree reproduces the serial walk, over three blocks.
  Case c = sphereCase(40000, 31);
  Rng rng(32);
  for (auto& v : c.normals) v = (v + 0.8 * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal())).normalized();
  const LargeVector<Eigen::Vector3d> ref = serialPrim(c.normals, c.mo.sorted, c.graph);
  pss::NormalOrientationOptions o;
  o.exact_costs = true;
  LargeVector<Eigen::Vector3d> exact = c.normals, levels = c.normals;
  pss::propagateNormalOrientation(exact, c.usable, c.mo.sorted, c.graph, o);
  o.exact_costs = false;
  pss::propagateNormalOrientation(levels, c.usable, c.mo.sorted, c.graph, o);
  std::size_t differ_exact = 0, differ_levels = 0;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    differ_exact += exact[i] != ref[i];
    differ_levels += levels[i] != ref[i];
  }
  EXPECT_EQ(differ_exact, 0u);
  EXPECT_GT(differ_levels, 0u);  // the quantised tree is another one: the test can tell them apart
}

TEST(EllipsoidFlip, NormalAndT2KeepTheFrameRightHanded) {
  pss::Ellipsoid e;
  e.t1 = Eigen::Vector3d(1, 1, 0).normalized();
  e.normal = Eigen::Vector3d(0, 0, 1);
  e.t2 = e.normal.cross(e.t1);
  e.a1 = 3, e.a2 = 2, e.a3 = 1;
  const pss::Ellipsoid before = e;
  e.flip();
  EXPECT_EQ(e.normal, -before.normal);
  EXPECT_EQ(e.t2, -before.t2);
  EXPECT_EQ(e.t1, before.t1);
  EXPECT_NEAR((e.t1.cross(e.t2) - e.normal).norm(), 0.0, 1e-12);
  EXPECT_TRUE(e.transform().isApprox(before.transform() * Eigen::Vector3d(1, -1, -1).asDiagonal()));

  pss::PointEllipsoid q = pss::toPointEllipsoid(before);
  pss::flip(q);
  const pss::PointEllipsoid ref = pss::toPointEllipsoid(e);
  EXPECT_EQ(q.normal_x, ref.normal_x);
  EXPECT_EQ(q.normal_y, ref.normal_y);
  EXPECT_EQ(q.normal_z, ref.normal_z);
  EXPECT_EQ(q.t2_x, ref.t2_x);
  EXPECT_EQ(q.t2_y, ref.t2_y);
  EXPECT_EQ(q.t2_z, ref.t2_z);
  EXPECT_EQ(q.t1_x, ref.t1_x);
  EXPECT_EQ(q.a1, ref.a1);
}

}  // namespace
