// Tests of pss/surface/bounding_volume_hierarchy.h (the hierarchy over per-sample volumes of
// math.md section 4): every box in exactly one leaf, node boxes enclosing their children, the
// depth bound of median splits, a deterministic layout, and ray and box queries walked over
// nodes() that find every box a brute-force double-precision test finds on random boxes (the
// float boxes are conservative: extra candidates are near misses within the padding only).
#include <pss/common/exceptions.h>
#include <pss/surface/bounding_volume_hierarchy.h>

#include "support/samplers.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <set>
#include <string>
#include <vector>

namespace {

using pss::BoundingVolumeHierarchy;
using pss::test::Rng;

struct Boxes {
  std::vector<Eigen::Vector3d> lo, hi;
};

// n boxes in the unit cube with random centres and half-sizes in [0, max_half] per axis.
Boxes randomBoxes(std::size_t n, double max_half, std::uint64_t seed) {
  Rng rng(seed);
  Boxes b;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d c(rng.uniform(), rng.uniform(), rng.uniform());
    const Eigen::Vector3d e(rng.uniform(0, max_half), rng.uniform(0, max_half), rng.uniform(0, max_half));
    b.lo.push_back(c - e);
    b.hi.push_back(c + e);
  }
  return b;
}

// Double-precision slab test of the ray o + t d, t in [0, tmax], against [lo, hi].
bool rayMeetsBox(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double tmax, const Eigen::Vector3d& lo,
                 const Eigen::Vector3d& hi, double& t_entry) {
  double t0 = 0, t1 = tmax;
  for (int k = 0; k < 3; ++k) {
    if (d[k] == 0) {
      if (o[k] < lo[k] || o[k] > hi[k]) return false;
      continue;
    }
    double a = (lo[k] - o[k]) / d[k], b = (hi[k] - o[k]) / d[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  t_entry = t0;
  return t0 <= t1;
}

bool boxesOverlap(const Eigen::Vector3d& alo, const Eigen::Vector3d& ahi, const Eigen::Vector3d& blo,
                  const Eigen::Vector3d& bhi) {
  return (alo.array() <= bhi.array()).all() && (blo.array() <= ahi.array()).all();
}

// Primitives of every leaf whose node box the query accepts, by an explicit-stack walk.
std::set<std::uint32_t> walk(const BoundingVolumeHierarchy& bvh,
                             const std::function<bool(const BoundingVolumeHierarchy::Node&)>& accept) {
  std::set<std::uint32_t> found;
  std::uint32_t stack[BoundingVolumeHierarchy::kMaxDepth + 1];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const std::uint32_t i = stack[--top];
    const auto& node = bvh.nodes()[i];
    if (!accept(node)) continue;
    if (node.leaf()) {
      for (std::uint32_t k = node.first; k < node.first + node.count; ++k) found.insert(bvh.order()[k]);
    } else {
      stack[top++] = node.first;
      stack[top++] = i + 1;
    }
  }
  return found;
}

std::set<std::uint32_t> rayQuery(const BoundingVolumeHierarchy& bvh, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                 float tmax) {
  const float of[3] = {float(o.x()), float(o.y()), float(o.z())};
  const float inv[3] = {1.0f / float(d.x()), 1.0f / float(d.y()), 1.0f / float(d.z())};
  return walk(bvh, [&](const BoundingVolumeHierarchy::Node& n) {
    float t;
    return BoundingVolumeHierarchy::intersect(n, of, inv, 0.0f, tmax, t);
  });
}

// A random ray: origin outside or inside the unit cube; some directions along an axis or in a
// coordinate plane (infinite 1 / d).
void randomRay(Rng& rng, int i, Eigen::Vector3d& o, Eigen::Vector3d& d) {
  o = Eigen::Vector3d(rng.uniform(-0.5, 1.5), rng.uniform(-0.5, 1.5), rng.uniform(-0.5, 1.5));
  d = Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
  if (i % 7 == 0) d[i % 3] = 0;
  if (i % 11 == 0) d = Eigen::Vector3d::Unit(i % 3) * (i % 2 ? 1.0 : -1.0);
  d.normalize();
}

// ---------------------------------------------------------------------------------------------
// Structure

TEST(BoundingVolumeHierarchy, LeavesCoverEveryBoxOnce) {
  Rng rng(10);
  std::vector<Eigen::Vector3d> lo, hi;
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d c(rng.uniform(), rng.uniform(), rng.uniform());
    lo.push_back(c - Eigen::Vector3d::Constant(0.01));
    hi.push_back(c + Eigen::Vector3d::Constant(0.02));
  }
  pss::BoundingVolumeHierarchy bvh;
  bvh.build(lo, hi, 4);
  std::vector<int> seen(1000, 0);
  int depth_max = 0;
  std::function<void(std::uint32_t, int)> walk = [&](std::uint32_t i, int depth) {
    depth_max = std::max(depth_max, depth);
    const auto& node = bvh.nodes()[i];
    if (node.leaf()) {
      EXPECT_LE(node.count, 4u);
      for (std::uint32_t k = node.first; k < node.first + node.count; ++k) {
        const std::uint32_t b = bvh.order()[k];
        ++seen[b];
        for (int a = 0; a < 3; ++a) {
          EXPECT_LE(node.lo[a], lo[b](a));
          EXPECT_GE(node.hi[a], hi[b](a));
        }
      }
      return;
    }
    walk(i + 1, depth + 1);
    walk(node.first, depth + 1);
  };
  walk(0, 0);
  for (int c : seen) EXPECT_EQ(c, 1);
  EXPECT_LE(depth_max, 10);  // median splits: ceil(log2(1000 / 4)) + 1
  EXPECT_THROW(bvh.build({}, {}), pss::InvalidInputError);
  EXPECT_THROW(bvh.build(hi, lo), pss::InvalidInputError);
}

TEST(BoundingVolumeHierarchy, InnerBoxesEncloseTheirChildren) {
  const Boxes b = randomBoxes(3000, 0.02, 3);
  BoundingVolumeHierarchy bvh;
  bvh.build(b.lo, b.hi, 2);
  const auto& nodes = bvh.nodes();
  std::size_t inner = 0, leaves = 0;
  for (std::uint32_t i = 0; i < nodes.size(); ++i) {
    if (nodes[i].leaf()) {
      ++leaves;
      continue;
    }
    ++inner;
    ASSERT_LT(nodes[i].first, nodes.size());
    EXPECT_GT(nodes[i].first, i + 1);  // depth-first: the left subtree comes first
    for (std::uint32_t c : {i + 1, nodes[i].first})
      for (int a = 0; a < 3; ++a) {
        EXPECT_LE(nodes[i].lo[a], nodes[c].lo[a]);
        EXPECT_GE(nodes[i].hi[a], nodes[c].hi[a]);
      }
  }
  EXPECT_EQ(leaves, inner + 1);  // a full binary tree
  EXPECT_EQ(bvh.order().size(), b.lo.size());
  EXPECT_EQ(bvh.memoryBytes(),
            nodes.size() * sizeof(BoundingVolumeHierarchy::Node) + bvh.order().size() * sizeof(std::uint32_t));
  EXPECT_EQ(sizeof(BoundingVolumeHierarchy::Node), 32u);
}

TEST(BoundingVolumeHierarchy, DeterministicLayout) {
  Boxes b = randomBoxes(2000, 0.01, 4);
  // Many equal centres along x: the tie break by index must fix the split.
  for (std::size_t i = 0; i < b.lo.size(); i += 3) {
    const double w = 0.5 * (b.hi[i].x() - b.lo[i].x());
    b.lo[i].x() = 0.5 - w;
    b.hi[i].x() = 0.5 + w;
  }
  BoundingVolumeHierarchy a, c;
  a.build(b.lo, b.hi, 4);
  c.build(b.lo, b.hi, 4);
  ASSERT_EQ(a.nodes().size(), c.nodes().size());
  EXPECT_EQ(std::memcmp(a.nodes().data(), c.nodes().data(), a.nodes().size() * sizeof(BoundingVolumeHierarchy::Node)),
            0);
  EXPECT_EQ(a.order(), c.order());
  // One box, leaf size 1: a single leaf.
  BoundingVolumeHierarchy one;
  EXPECT_TRUE(one.empty());
  one.build({Eigen::Vector3d::Zero()}, {Eigen::Vector3d::Ones()}, 1);
  ASSERT_EQ(one.nodes().size(), 1u);
  EXPECT_TRUE(one.nodes()[0].leaf());
  EXPECT_FALSE(one.empty());
}

// ---------------------------------------------------------------------------------------------
// Queries against brute force

TEST(BoundingVolumeHierarchy, RayQueriesFindEveryBoxBruteForceFinds) {
  const Boxes b = randomBoxes(4000, 0.06, 5);
  const int rays = 400;
  for (int leaf_size : {1, 4}) {
    BoundingVolumeHierarchy bvh;
    bvh.build(b.lo, b.hi, leaf_size);
    Rng rng(6);
    std::size_t truth_total = 0, found_total = 0;
    for (int r = 0; r < rays; ++r) {
      Eigen::Vector3d o, d;
      randomRay(rng, r, o, d);
      const double tmax = (r % 5 == 0) ? 0.4 : 10.0;  // some short segments
      const std::set<std::uint32_t> found = rayQuery(bvh, o, d, float(tmax));
      found_total += found.size();
      for (std::uint32_t i = 0; i < b.lo.size(); ++i) {
        double t;
        const bool hit = rayMeetsBox(o, d, tmax, b.lo[i], b.hi[i], t);
        if (hit) {
          ++truth_total;
          EXPECT_TRUE(found.count(i)) << "ray " << r << " misses box " << i;
        } else if (leaf_size == 1 && found.count(i)) {
          // A leaf of one box is that box padded by 1e-5 of the scene, rounded outwards.
          const Eigen::Vector3d pad = Eigen::Vector3d::Constant(1e-4);
          EXPECT_TRUE(rayMeetsBox(o, d, tmax + 1e-4, b.lo[i] - pad, b.hi[i] + pad, t)) << "ray " << r << " box " << i;
        }
      }
    }
    std::printf("[ measured ] leaf size %d: %zu ray/box hits, %zu candidates from the hierarchy\n", leaf_size,
                truth_total, found_total);
    EXPECT_GT(truth_total, std::size_t(rays));                     // the rays do meet boxes
    EXPECT_LT(found_total, std::size_t(rays) * b.lo.size() / 20);  // and the hierarchy prunes the rest
  }
}

TEST(BoundingVolumeHierarchy, SlabEntryParameter) {
  // One box [0, 1]^3 as one leaf: the entry parameter of the padded float box is at most the
  // exact one, and close to it; a ray lying in a face plane (0 * inf) is not dropped.
  BoundingVolumeHierarchy bvh;
  bvh.build({Eigen::Vector3d::Zero()}, {Eigen::Vector3d::Ones()}, 1);
  const auto& node = bvh.nodes()[0];
  const float o[3] = {-2.0f, 0.5f, 0.5f};
  const float inf = std::numeric_limits<float>::infinity();
  const float inv[3] = {1.0f, inf, inf};
  float t = -1;
  ASSERT_TRUE(BoundingVolumeHierarchy::intersect(node, o, inv, 0.0f, 100.0f, t));
  EXPECT_LE(t, 2.0f);
  EXPECT_NEAR(t, 2.0f, 1e-4f);
  EXPECT_FALSE(BoundingVolumeHierarchy::intersect(node, o, inv, 0.0f, 1.9f, t));  // segment ends before the box
  const float away[3] = {-1.0f, inf, inf};
  EXPECT_FALSE(BoundingVolumeHierarchy::intersect(node, o, away, 0.0f, 100.0f, t));
  const float in_plane[3] = {node.lo[0], 0.5f, -1.0f};  // on the padded face x = lo, moving along +z
  const float along_z[3] = {inf, inf, 1.0f};
  EXPECT_TRUE(BoundingVolumeHierarchy::intersect(node, in_plane, along_z, 0.0f, 100.0f, t));
  EXPECT_NEAR(t, 1.0f, 1e-4f);
}

TEST(BoundingVolumeHierarchy, BoxQueriesFindEveryOverlappingBox) {
  const Boxes b = randomBoxes(4000, 0.03, 7);
  BoundingVolumeHierarchy bvh;
  bvh.build(b.lo, b.hi, 4);
  Rng rng(8);
  std::size_t truth_total = 0, found_total = 0;
  for (int q = 0; q < 300; ++q) {
    const Eigen::Vector3d c(rng.uniform(-0.1, 1.1), rng.uniform(-0.1, 1.1), rng.uniform(-0.1, 1.1));
    const Eigen::Vector3d e = Eigen::Vector3d::Constant(rng.uniform(0, 0.1));
    const Eigen::Vector3d qlo = c - e, qhi = c + e;
    const std::set<std::uint32_t> found = walk(bvh, [&](const BoundingVolumeHierarchy::Node& n) {
      const Eigen::Vector3d nlo(n.lo[0], n.lo[1], n.lo[2]), nhi(n.hi[0], n.hi[1], n.hi[2]);
      return boxesOverlap(nlo, nhi, qlo, qhi);
    });
    found_total += found.size();
    for (std::uint32_t i = 0; i < b.lo.size(); ++i)
      if (boxesOverlap(b.lo[i], b.hi[i], qlo, qhi)) {
        ++truth_total;
        EXPECT_TRUE(found.count(i)) << "query " << q << " misses box " << i;
      }
  }
  std::printf("[ measured ] box queries: %zu overlaps, %zu candidates\n", truth_total, found_total);
  EXPECT_GT(truth_total, 300u);
  EXPECT_LT(found_total, 300 * b.lo.size() / 20);
}

// ---------------------------------------------------------------------------------------------
// Misuse throws, naming the function and the bad value

TEST(BoundingVolumeHierarchy, InvalidInput) {
  auto expectThrow = [](const Boxes& b, int leaf, const char* what) {
    BoundingVolumeHierarchy bvh;
    try {
      bvh.build(b.lo, b.hi, leaf);
      ADD_FAILURE() << what << " accepted";
    } catch (const pss::InvalidInputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("BoundingVolumeHierarchy::build"), std::string::npos) << msg;
      EXPECT_NE(msg.find(what), std::string::npos) << msg;
    }
  };
  Boxes b = randomBoxes(10, 0.1, 9);
  expectThrow(b, 0, "leaf_size");
  Boxes fewer = b;
  fewer.hi.pop_back();
  expectThrow(fewer, 4, "one upper corner per lower corner");
  Boxes nan = b;
  nan.lo[3].y() = std::numeric_limits<double>::quiet_NaN();
  expectThrow(nan, 4, "box 3");
  Boxes inverted = b;
  std::swap(inverted.lo[5], inverted.hi[5]);
  inverted.lo[5] += Eigen::Vector3d::Constant(1e-3);
  expectThrow(inverted, 4, "box 5");
}

}  // namespace
