// The radii chosen from the data of one tile, exact for its interior (tile_scales.h).
#include <pss/tiles/tile_scales.h>

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/morton.h>
#include <pss/common/neighbor_graph.h>
#include <pss/surface/scale_selection_graph.h>
#include <pss/tiles/tile_processing.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <tuple>

namespace pss {
namespace tiles {
namespace {

/** The neighbour search's key of a squared distance: rounded up to float (grid_knn.cpp). */
std::uint32_t distanceKey(double d2) {
  const float f = static_cast<float>(d2);
  std::uint32_t bits;
  std::memcpy(&bits, &f, 4);
  if (static_cast<double>(f) < d2) ++bits;
  return bits;
}

/** A candidate neighbour: the whole cloud's order (key, Morton key, input index), tile index. */
struct Candidate {
  std::uint32_t key;
  std::uint64_t morton, index;
  int q;
  bool operator<(const Candidate& o) const { return std::tie(key, morton, index) < std::tie(o.key, o.morton, o.index); }
};

}  // namespace

TileScales scalesOfTile(const std::vector<TilePoint>& points, const TileGrid& grid, int tile, double halo,
                        const ScaleSelectionOptions& options, const CloudSummary& summary, int threads) {
  const std::string fn = "pss::tiles::scalesOfTile";
  const ScaleNeighborCounts counts = scaleNeighborCounts(options, static_cast<std::size_t>(summary.finite), fn);
  const int K = counts.K;
  TileScales out;
  const std::size_t n = points.size();
  std::vector<std::size_t> interior;
  for (std::size_t i = 0; i < n; ++i)
    if (points[i].interior) interior.push_back(i);
  const std::size_t m = interior.size();
  out.index.resize(m);
  for (std::size_t a = 0; a < m; ++a) out.index[a] = points[interior[a]].index;
  if (m == 0) return out;
  const bool everything = grid.coversAll(tile, halo, summary.lo, summary.hi);
  if (n <= static_cast<std::size_t>(K)) {
    if (everything)
      throw InvalidInputError(fn + ": the tile holds " + std::to_string(n) + " points, fewer than K + 1 = " +
                              std::to_string(K + 1) + " (it is not the whole cloud of " +
                              std::to_string(summary.finite) + " finite points)");
    out.needed_halo = std::max(2.0 * halo, grid.size);  // too few to tell: wider
    return out;
  }
  // The selection's coordinates: relative to the first finite point (pss::setupSupports); the
  // Morton keys in the box of those coordinates (pss::mortonOrder of the whole cloud).
  const Eigen::Vector3d origin = summary.first;
  const Eigen::Vector3d lo = summary.lo - origin, hi = summary.hi - origin;
  const double fine = std::max((hi - lo).maxCoeff(), 1e-300) / 1048576.0;
  std::vector<Eigen::Vector3d> p(n);
  std::vector<std::uint64_t> morton(n);
  for (std::size_t i = 0; i < n; ++i) {
    p[i] = Eigen::Vector3d(points[i].x, points[i].y, points[i].z) - origin;
    morton[i] = mortonKey(p[i], lo, fine);
  }
  auto candidate = [&](std::size_t i, int q) {
    return Candidate{distanceKey((p[q] - p[i]).squaredNorm()), morton[q], points[q].index, q};
  };
  const int nthreads = detail::threadCount(threads);

  // The K lists of every loaded point in the whole cloud's order: the tile's kk nearest
  // re-ranked; a list cut inside a tie at rank K (the K-th key reaches the last) is scanned,
  // or, when many are (lattices), the search is made longer.
  LargeVector<int> rows(n * static_cast<std::size_t>(K));
  std::vector<int> row_counts(n, K);
  int kk = static_cast<int>(std::min<std::size_t>(n - 1, static_cast<std::size_t>(K) + 8));
  std::vector<unsigned char> cut(n, 0);
  for (;;) {
    const NeighborGraph g = kNearestNeighborGraph(p, kk, nthreads);
    std::int64_t cuts = 0;
#pragma omp parallel num_threads(nthreads) reduction(+ : cuts)
    {
      std::vector<Candidate> c;
#pragma omp for schedule(dynamic, 256)
      for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(n); ++ii) {
        const std::size_t i = static_cast<std::size_t>(ii);
        c.clear();
        std::uint32_t last = 0;
        for (const int* q = g.begin(i); q != g.end(i); ++q) {
          c.push_back(candidate(i, *q));
          last = std::max(last, c.back().key);
        }
        std::sort(c.begin(), c.end());
        cut[i] = kk < static_cast<int>(n - 1) && c[K - 1].key >= last;
        cuts += cut[i];
        for (int j = 0; j < K; ++j) rows[i * K + j] = c[j].q;
      }
    }
    if (cuts <= std::max<std::int64_t>(64, static_cast<std::int64_t>(n / 100)) || kk == static_cast<int>(n - 1)) break;
    kk = static_cast<int>(std::min<std::size_t>(n - 1, 2 * static_cast<std::size_t>(kk)));
  }
#pragma omp parallel num_threads(nthreads)
  {
    std::vector<Candidate> c;
#pragma omp for schedule(dynamic, 1)
    for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(n); ++ii) {
      const std::size_t i = static_cast<std::size_t>(ii);
      if (!cut[i]) continue;
      c.clear();
      for (std::size_t q = 0; q < n; ++q)
        if (q != i) c.push_back(candidate(i, static_cast<int>(q)));
      std::nth_element(c.begin(), c.begin() + (K - 1), c.end());
      std::sort(c.begin(), c.begin() + K);
      for (int j = 0; j < K; ++j) rows[i * K + j] = c[j].q;
    }
  }
  const NeighborGraph g = NeighborGraph::fromRows(rows, K, row_counts);

  // The halo check. The data of a point w (its list, hmin, hmax, estimates; h0 with the
  // averages) is exact when the halo reaches d_K past w and past each of its first Kn (need_a).
  // The rate limit: every value is >= 0 and h_i <= h0_i <= hmax_i = max_scale d_K(i), so a
  // point j whose every chain of K-list edges to i is longer than hmax_i / L cannot change h_i
  // (its term through such a chain is at least L x the chain's length), in the whole cloud as
  // in the tile, after any number of passes. So h_i is exact when need_a <= halo over the
  // points of i's chains shorter than that, which lie within hmax_i / L of i: found by a search
  // over the tile's lists (the whole cloud's wherever need_a <= halo).
  if (!everything) {
    std::vector<double> need0(n), need_a(n), dk(n);
#pragma omp parallel for num_threads(nthreads) schedule(static, 256)
    for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(n); ++ii) {
      const std::size_t i = static_cast<std::size_t>(ii);
      double d = 0.0;
      for (const int* q = g.begin(i); q != g.end(i); ++q) d = std::max(d, (p[*q] - p[i]).norm());
      dk[i] = d;
      need0[i] = grid.haloFor(tile, points[i].x, points[i].y, d * (1.0 + kHaloSafety));
    }
#pragma omp parallel for num_threads(nthreads) schedule(static, 256)
    for (std::int64_t ii = 0; ii < static_cast<std::int64_t>(n); ++ii) {
      const std::size_t i = static_cast<std::size_t>(ii);
      double v = need0[i];
      for (const int* q = g.begin(i); q != g.begin(i) + counts.Kn; ++q) v = std::max(v, need0[*q]);
      need_a[i] = v;
    }
    double needed = 0.0;
#pragma omp parallel num_threads(nthreads) reduction(max : needed)
    {
      std::vector<std::int64_t> seen(n, -1);
      std::vector<int> queue;
#pragma omp for schedule(dynamic, 64)
      for (std::int64_t a = 0; a < static_cast<std::int64_t>(m); ++a) {
        const std::size_t i = interior[static_cast<std::size_t>(a)];
        const double reach = options.max_scale * dk[i] / options.lipschitz * (1.0 + kHaloSafety);
        queue.assign(1, static_cast<int>(i));
        seen[i] = a;
        double v = 0.0;
        for (std::size_t at = 0; at < queue.size(); ++at) {
          const int w = queue[at];
          v = std::max(v, need_a[w]);
          for (const int* q = g.begin(w); q != g.end(w); ++q)
            if (seen[*q] != a && (p[*q] - p[i]).norm() <= reach) {
              seen[*q] = a;
              queue.push_back(*q);
            }
        }
        needed = std::max(needed, v);
      }
    }
    out.needed_halo = needed;
    if (out.needed_halo > halo) return out;
  }
  ScaleSelection s;
  scaleRadiiOnGraph(p, g, counts, options, nthreads, s);
  out.radii.resize(m);
  for (std::size_t a = 0; a < m; ++a) out.radii[a] = s.radii[interior[a]];
  return out;
}

}  // namespace tiles
}  // namespace pss
