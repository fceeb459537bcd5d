// k-nearest neighbours by a nanoflann k-d tree (header-only, libnanoflann-dev): the fallback of
// the grid search (grid_knn.cpp), and the public kNN graph on top of that search.
#include <pss/common/detail/util.h>
#include "pss/common/exceptions.h"
#include "pss/common/morton.h"
#include "knn_tree.h"

#include <nanoflann.hpp>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdint>
#include <string>
#include <utility>

namespace pss {
namespace {

// Single-precision copy relative to the centroid: half the memory traffic of doubles; the
// inputs are PCL float coordinates anyway, so no ordering information is lost (ties aside).
struct PositionsAdaptor {
  const std::vector<float>& xyz;
  std::size_t kdtree_get_point_count() const { return xyz.size() / 3; }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return xyz[3 * i + d]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PositionsAdaptor>,
                                                 PositionsAdaptor, 3, unsigned>;

}  // namespace

namespace detail {

void kNearestNeighborsByTree(const LargeVector<Eigen::Vector3d>& positions, int k, int threads,
                             const std::vector<int>* queries, NeighborGraph& out) {
  const int n = static_cast<int>(positions.size());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : positions) mean += p;
  mean /= n;
  std::vector<float> xyz(3 * static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) xyz[3 * i + d] = static_cast<float>(positions[i](d) - mean(d));
  PositionsAdaptor adaptor{xyz};
  Tree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(12));
  tree.buildIndex();
  // Queries in Morton order of their cells: consecutive queries visit the same tree nodes
  // (the results are stored by index, so the order changes nothing else).
  std::vector<int> sorted;
  if (queries) {
    sorted = *queries;
  } else {
    Eigen::Vector3d lo = positions[0], hi = positions[0];
    for (const auto& p : positions) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const double extent = std::max((hi - lo).maxCoeff(), 1e-300);
    std::vector<std::pair<std::uint64_t, int>> keyed(n);
    for (int i = 0; i < n; ++i) keyed[i] = {mortonKey(positions[i], lo, extent / 1023.0), i};
    std::sort(keyed.begin(), keyed.end());
    sorted.resize(n);
    for (int q = 0; q < n; ++q) sorted[q] = keyed[q].second;
  }
  const int m = static_cast<int>(sorted.size());
  // The tree's float distances (relative to the mean) only propose candidates: the result is
  // the k + 1 smallest (squared distance in double rounded up to float, index), the order of
  // the grid search (grid_knn.cpp), whichever search answers a query. A candidate list is long
  // enough when no sample left out can be nearer than its (k+1)-th: its tree distance is at
  // least the list's last, and the float copy is off by at most `slack` (coordinates rounded
  // to float relative to the mean, and the float sums of the tree).
  float extent = 0.f;
  for (float v : xyz) extent = std::max(extent, std::abs(v));
  const double slack = 1e-6 * static_cast<double>(extent);
  auto keyOf = [&](int i, int j) {
    const double d2 = (positions[j] - positions[i]).squaredNorm();
    const float f = static_cast<float>(d2);
    std::uint32_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    bits += static_cast<double>(f) < d2;  // the next float up
    return static_cast<std::uint64_t>(bits) << 32 | static_cast<std::uint32_t>(j);
  };
  auto keyDistance = [](std::uint64_t key) {
    const std::uint32_t bits = static_cast<std::uint32_t>(key >> 32);
    float f;
    std::memcpy(&f, &bits, sizeof f);
    return std::sqrt(static_cast<double>(f));
  };
#pragma omp parallel num_threads(detail::threadCount(threads))
  {
    std::vector<unsigned> idx;
    std::vector<float> d2;
    std::vector<std::uint64_t> cand;
#pragma omp for schedule(dynamic, 1024)
    for (int q = 0; q < m; ++q) {
      const int i = sorted[q];
      for (int want = std::min(n, k + 9);; want = std::min(n, 2 * want)) {
        idx.resize(want);
        d2.resize(want);
        const std::size_t found = tree.knnSearch(xyz.data() + 3 * static_cast<std::size_t>(i), want, idx.data(), d2.data());
        cand.resize(found);
        for (std::size_t j = 0; j < found; ++j) cand[j] = keyOf(i, static_cast<int>(idx[j]));
        const std::size_t kk = std::min<std::size_t>(found, k + 1);
        std::partial_sort(cand.begin(), cand.begin() + kk, cand.end());
        const bool all = found < static_cast<std::size_t>(want) || want == n;
        const double last = std::sqrt(static_cast<double>(d2[found - 1]));
        if (!all && !(kk == static_cast<std::size_t>(k + 1) && keyDistance(cand[k]) * (1.0 + 1e-6) + slack < last - slack))
          continue;
        int* list = out.indices.data() + out.offsets[i];
        int c = 0;
        for (std::size_t j = 0; j < kk && c < k; ++j)
          if (static_cast<int>(static_cast<std::uint32_t>(cand[j])) != i) list[c++] = static_cast<int>(static_cast<std::uint32_t>(cand[j]));
        break;
      }
    }
  }
}

}  // namespace detail

MortonOrder mortonOrder(const std::vector<Eigen::Vector3d>& positions) {
  MortonOrder mo;
  const int n = static_cast<int>(positions.size());
  if (n == 0) return mo;
  Eigen::Vector3d lo = positions[0], hi = positions[0];
  for (const auto& p : positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  mo.lo = lo;
  mo.fine = std::max((hi - lo).maxCoeff(), 1e-300) / 1048576.0;
  LargeVector<std::pair<std::uint64_t, int>> keyed(n);
  for (int i = 0; i < n; ++i) keyed[i] = {mortonKey(positions[i], lo, mo.fine), i};
  std::sort(keyed.begin(), keyed.end());
  mo.order.resize(n);
  mo.sorted.resize(n);
  for (int q = 0; q < n; ++q) {
    mo.order[q] = keyed[q].second;
    mo.sorted[q] = positions[mo.order[q]];
  }
  return mo;
}

NeighborGraph kNearestNeighborGraph(const std::vector<Eigen::Vector3d>& positions, int k, int threads) {
  const int n = static_cast<int>(positions.size());
  if (n == 0) throw InvalidInputError("kNearestNeighborGraph: the point set is empty");
  if (k < 1 || k >= n)
    throw InvalidInputError("kNearestNeighborGraph: k = " + std::to_string(k) + " must be in [1, " +
                            std::to_string(n - 1) + "] for " + std::to_string(n) + " points");
  // The grid search wants Morton order: sort, search, map back.
  const MortonOrder mo = mortonOrder(positions);
  std::vector<int> rank(n);
  for (int q = 0; q < n; ++q) rank[mo.order[q]] = q;
  const NeighborGraph g = kNearestNeighborGraph(mo, k, threads);
  NeighborGraph out;
  out.offsets = g.offsets;
  out.indices.resize(g.indices.size());
  for (int i = 0; i < n; ++i) {
    const int* src = g.begin(rank[i]);
    int* dst = out.indices.data() + static_cast<std::size_t>(i) * k;
    for (int a = 0; a < k; ++a) dst[a] = mo.order[src[a]];
  }
  return out;
}

NeighborGraph kNearestNeighborGraph(const MortonOrder& order, int k, int threads) {
  return detail::kNearestNeighborGraphOnGrid(order.sorted, k, threads, order.lo, order.fine);
}

}  // namespace pss
