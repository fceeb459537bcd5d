// Tests of pss/common/neighbor_graph.h: the exact kNN graph against brute force, its
// symmetrisation (materialised and compact), the compressed lists and the Morton order.
#include <pss/common/exceptions.h>
#include <pss/common/morton.h>
#include <pss/common/neighbor_graph.h>

#include "support/samplers.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <utility>
#include <string>
#include <vector>

namespace {

using pss::test::Rng;

std::vector<Eigen::Vector3d> randomPoints(int n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<Eigen::Vector3d> c;
  for (int i = 0; i < n; ++i) {
    // Float coordinates, as the clouds the library reads.
    const float x = float(rng.uniform(-1, 1)), y = float(rng.uniform(-1, 1)), z = float(rng.uniform(-1, 1));
    c.emplace_back(x, y, z);
  }
  return c;
}

// The message of the InvalidInputError that f throws ("" when it throws none).
std::string invalidInputMessage(const std::function<void()>& f) {
  try {
    f();
  } catch (const pss::InvalidInputError& e) {
    return e.what();
  }
  return "";
}

TEST(KNearestNeighborGraph, ThreadCountDoesNotChangeResults) {
  const auto cloud = randomPoints(3000, 3);
  EXPECT_EQ(pss::kNearestNeighborGraph(cloud, 10, 1).toLists(), pss::kNearestNeighborGraph(cloud, 10, 2).toLists());
}

TEST(KNearestNeighborGraph, InMortonOrderIsTheSameGraph) {
  const auto cloud = randomPoints(800, 7);
  const pss::MortonOrder mo = pss::mortonOrder(cloud);
  const pss::NeighborGraph w = pss::kNearestNeighborGraph(mo, 8);
  const pss::NeighborGraph c = pss::kNearestNeighborGraph(cloud, 8);
  ASSERT_EQ(w.size(), cloud.size());
  for (std::size_t q = 0; q < w.size(); ++q) {
    const int i = mo.order[q];
    ASSERT_EQ(w.degree(q), c.degree(i));
    for (std::size_t a = 0; a < w.degree(q); ++a) EXPECT_EQ(mo.order[w.begin(q)[a]], c.begin(i)[a]) << i;
  }
}

TEST(KNearestNeighborGraph, BadInputThrows) {
  const auto cloud = randomPoints(20, 6);
  const std::vector<Eigen::Vector3d> empty;
  const std::pair<std::function<void()>, std::string> cases[] = {
      {[&] { pss::kNearestNeighborGraph(cloud, 0); }, "k = 0"},
      {[&] { pss::kNearestNeighborGraph(cloud, -3); }, "k = -3"},
      {[&] { pss::kNearestNeighborGraph(cloud, 20); }, "k = 20"},  // k must be < n
      {[&] { pss::kNearestNeighborGraph(empty, 3); }, "empty"},
      {[&] { pss::kNearestNeighborGraph(pss::mortonOrder(cloud), 25); }, "k = 25"},
  };
  for (const auto& c : cases) {
    const std::string what = invalidInputMessage(c.first);
    EXPECT_NE(what.find("kNearestNeighborGraph"), std::string::npos) << what;
    EXPECT_NE(what.find(c.second), std::string::npos) << what;
  }
  // An InvalidInputError is a pcl::PCLException (architecture.md: catchable like PCL's).
  EXPECT_THROW(pss::kNearestNeighborGraph(cloud, 0), pcl::PCLException);
}

// (moved from test_neighborhood.cpp: the same inputs and expectations as pss::symmetrize had)
TEST(SymmetrizeNeighborGraph, SmallGraph) {
  // 0 -> {1}, 1 -> {2}, 2 -> {1}, 3 -> {0, 2}
  const std::vector<std::vector<int>> knn = {{1}, {2}, {1}, {2, 0}};
  const auto s = pss::symmetrizeNeighborGraph(pss::NeighborGraph::fromLists(knn)).toLists();
  const std::vector<std::vector<int>> expected = {{1, 3}, {0, 2}, {1, 3}, {0, 2}};
  EXPECT_EQ(s, expected);
  // The compact form holds the same sets.
  EXPECT_EQ(pss::symmetricNeighborGraph(pss::NeighborGraph::fromLists(knn)).toLists(), expected);
}

TEST(SymmetrizeNeighborGraph, OnRealGraph) {
  const auto cloud = randomPoints(300, 4);
  const pss::NeighborGraph g = pss::kNearestNeighborGraph(cloud, 6);
  const auto knn = g.toLists();
  const auto s = pss::symmetrizeNeighborGraph(g).toLists();
  for (int i = 0; i < int(s.size()); ++i) {
    EXPECT_TRUE(std::is_sorted(s[i].begin(), s[i].end()));
    EXPECT_EQ(std::adjacent_find(s[i].begin(), s[i].end()), s[i].end()) << "duplicates";
    // N_i contains kNN(i) and is symmetric: j in N_i <=> i in N_j (math.md section 7).
    for (int j : knn[i]) EXPECT_TRUE(std::binary_search(s[i].begin(), s[i].end(), j));
    for (int j : s[i]) {
      EXPECT_TRUE(std::binary_search(s[j].begin(), s[j].end(), i));
      const bool forward = std::find(knn[i].begin(), knn[i].end(), j) != knn[i].end();
      const bool backward = std::find(knn[j].begin(), knn[j].end(), i) != knn[j].end();
      EXPECT_TRUE(forward || backward);
    }
  }
  // Compact and materialised forms agree, for any thread count; without symmetrisation the
  // compact form is the kNN graph itself.
  EXPECT_EQ(pss::symmetricNeighborGraph(g, true, true, 1).toLists(), s);
  EXPECT_EQ(pss::symmetricNeighborGraph(g, true, true, 2).toLists(), s);
  EXPECT_EQ(pss::symmetrizeNeighborGraph(g, 2).toLists(), s);
  auto plain = knn;
  for (auto& l : plain) std::sort(l.begin(), l.end());
  EXPECT_EQ(pss::symmetricNeighborGraph(g, false, true).toLists(), plain);
}

TEST(SymmetricNeighborGraph, DropsSelfRepeatsAndBadIndices) {
  const std::vector<std::vector<int>> knn = {{0, 1, 1, 7}, {-1, 0}, {1}};
  const auto s = pss::symmetricNeighborGraph(pss::NeighborGraph::fromLists(knn)).toLists();
  const std::vector<std::vector<int>> expected = {{1}, {0, 2}, {1}};
  EXPECT_EQ(s, expected);
  EXPECT_EQ(pss::symmetrizeNeighborGraph(pss::NeighborGraph::fromLists({{1, 9}, {}})).toLists(),
            (std::vector<std::vector<int>>{{1}, {0}}));
}

TEST(SymmetricNeighborGraph, OrderMapsToCallerIndices) {
  pss::SymmetricNeighborGraph g = pss::symmetricNeighborGraph(pss::NeighborGraph::fromLists({{1}, {2}, {}}));
  g.order.assign({2, 0, 1});  // working 0 is caller 2, ...
  // Working edges 0-1, 1-2 are caller edges 2-0, 0-1.
  EXPECT_EQ(g.toLists(), (std::vector<std::vector<int>>{{1, 2}, {0}, {0}}));
}

TEST(NeighborGraph, ListsAndRows) {
  const std::vector<std::vector<int>> lists = {{3, 1}, {}, {0, 2, 1}};
  const pss::NeighborGraph g = pss::NeighborGraph::fromLists(lists);
  ASSERT_EQ(g.size(), 3u);
  EXPECT_EQ(g.degree(0), 2u);
  EXPECT_EQ(g.degree(1), 0u);
  EXPECT_EQ(g.degree(2), 3u);
  EXPECT_EQ(g.toLists(), lists);
  pss::LargeVector<int> rows = {3, 1, -9, -9, -9, -9, 0, 2, 1};
  EXPECT_EQ(pss::NeighborGraph::fromRows(rows, 3, {2, 0, 3}).toLists(), lists);
  EXPECT_EQ(pss::NeighborGraph().size(), 0u);
}

TEST(MortonOrder, SortsByKeyAndIsIdempotent) {
  const auto cloud = randomPoints(2000, 9);
  const pss::MortonOrder mo = pss::mortonOrder(cloud);
  ASSERT_EQ(mo.order.size(), cloud.size());
  std::vector<int> perm(mo.order.begin(), mo.order.end());
  std::sort(perm.begin(), perm.end());
  for (int i = 0; i < int(perm.size()); ++i) ASSERT_EQ(perm[i], i) << "not a permutation";
  for (std::size_t q = 0; q < cloud.size(); ++q) {
    EXPECT_EQ(mo.sorted[q], cloud[mo.order[q]]);
    if (q > 0) {
      EXPECT_LE(pss::mortonKey(mo.sorted[q - 1], mo.lo, mo.fine), pss::mortonKey(mo.sorted[q], mo.lo, mo.fine));
    }
  }
  const pss::MortonOrder again = pss::mortonOrder(std::vector<Eigen::Vector3d>(mo.sorted.begin(), mo.sorted.end()));
  for (std::size_t q = 0; q < cloud.size(); ++q) EXPECT_EQ(again.order[q], static_cast<int>(q));
  EXPECT_TRUE(pss::mortonOrder({}).order.empty());
}

// The grid kNN against brute force, where a grid is weakest: three densities a thousand times
// apart (a tight blob, a sphere, sparse outliers far out: these go to the scan of all
// samples), a plane lattice full of equal distances, repeated points; and a sparse background
// of many points (these go to the k-d tree).
void expectExactKnn(const std::vector<Eigen::Vector3d>& pts, int k, int stride) {
  const int n = static_cast<int>(pts.size());
  const pss::NeighborGraph g1 = pss::kNearestNeighborGraph(pts, k, 1);
  const pss::NeighborGraph g2 = pss::kNearestNeighborGraph(pts, k, 2);
  ASSERT_EQ(g1.size(), static_cast<std::size_t>(n));
  EXPECT_EQ(g1.indices, g2.indices);  // identical for any thread count
  std::size_t wrong = 0;
  std::vector<double> all(n - 1);
  for (int i = 0; i < n; i += stride) {
    ASSERT_EQ(g1.degree(i), static_cast<std::size_t>(k));
    std::vector<double> got;
    for (const int* it = g1.begin(i); it != g1.end(i); ++it) {
      ASSERT_NE(*it, i);
      got.push_back((pts[*it] - pts[i]).squaredNorm());
    }
    EXPECT_TRUE(std::is_sorted(got.begin(), got.end(), [](double a, double b) { return a < b * (1 - 1e-6); })) << i;
    std::vector<int> ids(g1.begin(i), g1.end(i));
    std::sort(ids.begin(), ids.end());
    EXPECT_TRUE(std::adjacent_find(ids.begin(), ids.end()) == ids.end()) << "repeated neighbour of " << i;
    int a = 0;
    for (int j = 0; j < n; ++j)
      if (j != i) all[a++] = (pts[j] - pts[i]).squaredNorm();
    std::nth_element(all.begin(), all.begin() + (k - 1), all.end());
    const double kth = all[k - 1];
    // The k-th distance is the brute-force one (up to the float rounding of the keys).
    if (std::abs(*std::max_element(got.begin(), got.end()) - kth) > 1e-6 * kth + 1e-300) ++wrong;
  }
  EXPECT_EQ(wrong, 0u);
}

TEST(KNearestNeighborGraph, ExactAgainstBruteForceOnHardInputs) {
  pss::test::Rng rng(3);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 1500; ++i) pts.emplace_back(0.01 * rng.normal(), 0.01 * rng.normal(), 3 + 0.01 * rng.normal());
  for (const auto& p : pss::test::sphere(2000, 1.0, 0.0, 4)) pts.emplace_back(p.x, p.y, p.z);
  for (int i = 0; i < 40; ++i) pts.emplace_back(rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-50, 50));
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j) pts.emplace_back(5 + 0.1 * i, 0.1 * j, -4);
  for (int i = 0; i < 25; ++i) pts.emplace_back(-3, -3, -3);  // 25 copies: more than k + 1
  expectExactKnn(pts, 16, 1);
}

TEST(KNearestNeighborGraph, ExactWithASparseBackground) {
  pss::test::Rng rng(4);
  std::vector<Eigen::Vector3d> pts;
  for (const auto& p : pss::test::sphere(15000, 1.0, 0.002, 5)) pts.emplace_back(p.x, p.y, p.z);
  for (int i = 0; i < 3000; ++i) pts.emplace_back(rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-20, 20));
  expectExactKnn(pts, 16, 11);
}

// Every path of the search (grid, scan, k-d tree) returns the same lists: the k smallest
// (squared distance rounded up to float, working index), sorted, so that ties come out as
// documented (pss_tiles reproduces them per tile). A sparse background on a lattice with every
// point doubled (a tie at distance 0 and many equal distances) goes to the k-d tree.
TEST(KNearestNeighborGraph, TiesAreBrokenByTheWorkingIndexOnEveryPath) {
  std::vector<Eigen::Vector3d> pts;
  for (const auto& p : pss::test::sphere(15000, 1.0, 0.002, 5)) pts.emplace_back(p.x, p.y, p.z);
  for (int i = 0; i < 14; ++i)
    for (int j = 0; j < 14; ++j)
      for (int l = 0; l < 14; ++l)
        if ((i + j + l) % 2 == 0)
          for (int twin = 0; twin < 2; ++twin) pts.emplace_back(-24.0 + 3.5 * i, -24.0 + 3.5 * j, -24.0 + 3.5 * l);
  const int k = 8;
  const pss::MortonOrder mo = pss::mortonOrder(pts);
  const pss::NeighborGraph g = pss::kNearestNeighborGraph(mo, k, 2);
  const int n = static_cast<int>(pts.size());
  auto key = [](double d2, int j) {
    const float f = static_cast<float>(d2);
    std::uint32_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    bits += static_cast<double>(f) < d2;
    return static_cast<std::uint64_t>(bits) << 32 | static_cast<std::uint32_t>(j);
  };
  std::vector<std::uint64_t> all;
  std::size_t wrong = 0, checked = 0;
  for (int w = 0; w < n; ++w) {
    if (mo.sorted[w].norm() < 2.0 && w % 13 != 0) continue;  // every background point, some of the sphere
    all.clear();
    for (int j = 0; j < n; ++j)
      if (j != w) all.push_back(key((mo.sorted[j] - mo.sorted[w]).squaredNorm(), j));
    std::partial_sort(all.begin(), all.begin() + k, all.end());
    std::vector<int> want(k), got(g.begin(w), g.end(w));
    for (int a = 0; a < k; ++a) want[a] = static_cast<int>(static_cast<std::uint32_t>(all[a]));
    wrong += got != want;
    ++checked;
  }
  EXPECT_GT(checked, 2700u);
  EXPECT_EQ(wrong, 0u);
}
}  // namespace
