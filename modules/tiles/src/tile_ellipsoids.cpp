// The covariance ellipsoids of one tile, exact for its interior (tile_ellipsoids.h).
#include <pss/tiles/tile_ellipsoids.h>

#include <pss/common/detail/util.h>
#include <pss/common/ellipsoid.h>
#include <pss/common/exceptions.h>
#include <pss/common/morton.h>
#include <pss/common/neighbor_graph.h>
#include <pss/tiles/tile_processing.h>

#include "tile_samples.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

namespace pss {
namespace tiles {
namespace {

using internal::distanceKey;

/** The loaded points in double (as the estimation converts them) and their Morton keys in the
 *  whole cloud's box (pss::mortonOrder: its corner, 2^-20 of its largest extent). */
struct Loaded {
  std::vector<Eigen::Vector3d> p;
  std::vector<std::uint64_t> morton;
  Loaded(const std::vector<TilePoint>& points, const CloudSummary& summary) : p(points.size()), morton(points.size()) {
    const double fine = std::max((summary.hi - summary.lo).maxCoeff(), 1e-300) / 1048576.0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      p[i] = Eigen::Vector3d(points[i].x, points[i].y, points[i].z);
      morton[i] = mortonKey(p[i], summary.lo, fine);
    }
  }
  /** The rank of j as a neighbour of i (the search's (pos[j] - pos[i]).squaredNorm()). */
  NeighborRank rank(std::size_t i, std::size_t j, const std::vector<TilePoint>& points) const {
    NeighborRank r;
    r.key = distanceKey((p[j] - p[i]).squaredNorm());
    r.morton = morton[j];
    r.index = points[j].index;
    return r;
  }
};

std::vector<std::size_t> interiorOf(const std::vector<TilePoint>& points) {
  std::vector<std::size_t> interior;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (points[i].interior) interior.push_back(i);
  return interior;
}

/** The neighbours of loaded point i in the whole cloud's order among all loaded points (a
 *  scan): the first \a k, or (k < 0) every one up to the rank \a upto. Self excluded. */
void scanNeighbors(std::size_t i, int k, const NeighborRank& upto, const std::vector<TilePoint>& points, const Loaded& l,
                   std::vector<std::pair<NeighborRank, int>>& out) {
  out.clear();
  for (std::size_t q = 0; q < points.size(); ++q) {
    if (q == i) continue;
    const NeighborRank r = l.rank(i, q, points);
    if (k >= 0 || r <= upto) out.push_back({r, static_cast<int>(q)});
  }
  auto less = [](const auto& x, const auto& y) { return x.first < y.first; };
  if (k >= 0 && out.size() > static_cast<std::size_t>(k)) {
    std::nth_element(out.begin(), out.begin() + (k - 1), out.end(), less);
    out.resize(static_cast<std::size_t>(k));
  }
  std::sort(out.begin(), out.end(), less);
}

/** The tile's kNN graph (self excluded) of kk >= k + 8 neighbours: longer while more than a
 *  few of the points \a which have a list that \a cut (j, its keys) says is cut inside a tie at
 *  their rank (lattices, where the scans of all points would be quadratic); the few left are
 *  scanned by the caller. */
template <class Cut>
NeighborGraph tileGraph(const Loaded& l, int k, int threads, const std::vector<std::size_t>& which, Cut cut, int& kk) {
  const std::size_t n = l.p.size();
  kk = static_cast<int>(std::min<std::size_t>(n - 1, static_cast<std::size_t>(k) + 8));
  const int nthreads = detail::threadCount(threads);
  for (;;) {
    NeighborGraph g = kNearestNeighborGraph(l.p, kk, threads);
    if (kk == static_cast<int>(n - 1)) return g;
    std::int64_t cuts = 0;
#pragma omp parallel num_threads(nthreads) reduction(+ : cuts)
    {
      std::vector<std::uint32_t> keys;
#pragma omp for schedule(static)
      for (std::int64_t a = 0; a < static_cast<std::int64_t>(which.size()); ++a) {
        const std::size_t j = which[a];
        keys.clear();
        for (const int* q = g.begin(j); q != g.end(j); ++q) keys.push_back(distanceKey((l.p[*q] - l.p[j]).squaredNorm()));
        cuts += cut(j, keys) ? 1 : 0;
      }
    }
    if (cuts <= std::max<std::int64_t>(64, static_cast<std::int64_t>(which.size() / 100))) return g;
    kk = static_cast<int>(std::min<std::size_t>(n - 1, 2 * static_cast<std::size_t>(kk)));
  }
}

}  // namespace

TileKnnRanks knnRanksOfTile(const std::vector<TilePoint>& points, const TileGrid& grid, int tile, double halo, int k,
                            const CloudSummary& summary, int threads) {
  if (k < 1) throw InvalidInputError("pss::tiles::knnRanksOfTile: k must be at least 1");
  TileKnnRanks out;
  const std::size_t n = points.size();
  const std::vector<std::size_t> interior = interiorOf(points);
  const std::size_t m = interior.size();
  out.index.resize(m);
  out.kth.assign(m, 0.0);
  out.last.assign(m, NeighborRank());
  for (std::size_t a = 0; a < m; ++a) out.index[a] = points[interior[a]].index;
  if (m == 0) return out;
  const bool everything = grid.coversAll(tile, halo, summary.lo, summary.hi);
  if (n <= static_cast<std::size_t>(k)) {
    if (everything)
      throw InvalidInputError("pss::tiles::knnRanksOfTile: k = " + std::to_string(k) + " needs more than k points, got " +
                              std::to_string(n));
    out.needed_halo = std::max(2.0 * halo, grid.size);  // too few to tell: wider
    return out;
  }
  const Loaded l(points, summary);
  const int nthreads = detail::threadCount(threads);
  std::vector<double> need(m, 0.0);
  // The tile's kk nearest (its own tie order), re-ranked in the whole cloud's order: its first
  // k are the whole cloud's when they all lie below the list's last key, else a scan of all.
  int kk = 0;
  const NeighborGraph g = tileGraph(l, k, threads, interior,
                                    [k](std::size_t, std::vector<std::uint32_t>& keys) {
                                      const std::uint32_t last = *std::max_element(keys.begin(), keys.end());
                                      std::nth_element(keys.begin(), keys.begin() + (k - 1), keys.end());
                                      return keys[k - 1] >= last;
                                    },
                                    kk);
#pragma omp parallel num_threads(nthreads)
  {
    std::vector<std::pair<NeighborRank, int>> c(static_cast<std::size_t>(kk));
#pragma omp for schedule(dynamic, 256)
    for (std::int64_t a = 0; a < static_cast<std::int64_t>(m); ++a) {
      const std::size_t i = interior[a];
      const int* nb = g.begin(i);
      c.resize(static_cast<std::size_t>(kk));
      for (int j = 0; j < kk; ++j) c[j] = {l.rank(i, nb[j], points), nb[j]};
      std::uint32_t last_key = 0;
      for (int j = 0; j < kk; ++j) last_key = std::max(last_key, c[j].first.key);
      std::sort(c.begin(), c.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
      if (kk < static_cast<int>(n - 1) && c[k - 1].first.key >= last_key) scanNeighbors(i, k, NeighborRank(), points, l, c);
      double d = 0.0;
      for (int j = 0; j < k; ++j) d = std::max(d, (l.p[c[j].second] - l.p[i]).norm());  // as pss::setupSupports
      out.kth[a] = d;
      out.last[a] = c[k - 1].first;
      need[a] = everything ? 0.0 : grid.haloFor(tile, l.p[i].x(), l.p[i].y(), d * (1.0 + kHaloSafety));
    }
  }
  for (double v : need) out.needed_halo = std::max(out.needed_halo, v);
  return out;
}

TileEllipsoids ellipsoidsOfTile(const std::vector<TilePoint>& points, const std::vector<NeighborRank>& ranks,
                                const TileGrid& grid, int tile, double halo, const TileEllipsoidSettings& settings,
                                const CloudSummary& summary) {
  const std::string fn = "pss::tiles::ellipsoidsOfTile: ";
  const std::size_t n = points.size();
  const int k = settings.k;
  if (ranks.size() != n)
    throw InvalidInputError(fn + std::to_string(ranks.size()) + " ranks for " + std::to_string(n) + " points");
  if (k < 3) throw InvalidInputError(fn + "k = " + std::to_string(k) + " must be at least 3");
  TileEllipsoids out;
  const std::vector<std::size_t> interior = interiorOf(points);
  const std::size_t m = interior.size();
  out.index.resize(m);
  for (std::size_t a = 0; a < m; ++a) out.index[a] = points[interior[a]].index;
  if (m == 0) return out;
  // The halo check first: kNN(i) is loaded when the halo reaches d_k(i) past i (the reverse
  // neighbours are loaded by the support halos whatever the halo).
  const bool everything = grid.coversAll(tile, halo, summary.lo, summary.hi);
  if (!everything)
    for (std::size_t i : interior) {
      const double d = points[i].radius * (1.0 + kHaloSafety);
      out.needed_halo = std::max(out.needed_halo, grid.haloFor(tile, points[i].x, points[i].y, std::isfinite(d) ? d : HUGE_VAL));
    }
  if (out.needed_halo > halo) return out;
  if (n <= static_cast<std::size_t>(k))
    throw InvalidInputError(fn + "the tile holds " + std::to_string(n) + " points, fewer than k + 1 = " +
                            std::to_string(k + 1) + " (its radii or its halo are not those of the whole cloud)");
  const Loaded l(points, summary);
  const int nthreads = detail::threadCount(settings.options.threads);
  // L_j = { q : rank(j, q) <= ranks[j] }, the whole cloud's kNN(j) among the loaded points, in
  // rank order: from the tile's kk nearest of j when its rank lies below the list's last key,
  // else from a scan of all loaded points (ties of many equal distances).
  std::vector<std::size_t> all(n);
  for (std::size_t j = 0; j < n; ++j) all[j] = j;
  int kk = 0;
  const NeighborGraph g = tileGraph(l, k, settings.options.threads, all,
                                    [&ranks](std::size_t j, const std::vector<std::uint32_t>& keys) {
                                      return ranks[j].key >= *std::max_element(keys.begin(), keys.end());
                                    },
                                    kk);
  std::vector<int> loff(n + 1, 0), lidx(n * static_cast<std::size_t>(k));
  std::vector<int> count(n, 0);
#pragma omp parallel num_threads(nthreads)
  {
    std::vector<std::pair<NeighborRank, int>> c;
#pragma omp for schedule(dynamic, 256)
    for (std::int64_t j = 0; j < static_cast<std::int64_t>(n); ++j) {
      c.clear();
      std::uint32_t last_key = 0;
      for (const int* q = g.begin(j); q != g.end(j); ++q) {
        const NeighborRank r = l.rank(j, *q, points);
        last_key = std::max(last_key, r.key);
        if (r <= ranks[j]) c.push_back({r, *q});
      }
      if (kk < static_cast<int>(n - 1) && ranks[j].key >= last_key) {
        scanNeighbors(j, -1, ranks[j], points, l, c);
      } else {
        std::sort(c.begin(), c.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
      }
      // At most k (the whole cloud has k up to the rank); more means ranks of another cloud.
      count[j] = static_cast<int>(std::min<std::size_t>(c.size(), static_cast<std::size_t>(k) + 1));
      for (int a = 0; a < std::min(count[j], k); ++a) lidx[j * static_cast<std::size_t>(k) + a] = c[a].second;
    }
  }
  for (std::size_t j = 0; j < n; ++j)
    if (count[j] > k)
      throw InvalidInputError(fn + "point " + std::to_string(points[j].index) +
                              " has more than k neighbours up to its given rank (ranks not of the whole cloud)");
  auto list = [&](std::size_t j) { return lidx.data() + j * static_cast<std::size_t>(k); };
  // The edges j -> q of the whole cloud's kNN graph that end in an interior q, reversed (CSR).
  std::vector<std::size_t> roff(n + 1, 0);
  for (std::size_t j = 0; j < n; ++j)
    for (int a = 0; a < count[j]; ++a)
      if (points[list(j)[a]].interior) ++roff[list(j)[a] + 1];
  for (std::size_t q = 0; q < n; ++q) roff[q + 1] += roff[q];
  std::vector<int> rev(roff[n]);
  {
    std::vector<std::size_t> fill(roff.begin(), roff.end() - 1);
    for (std::size_t j = 0; j < n; ++j)
      for (int a = 0; a < count[j]; ++a)
        if (points[list(j)[a]].interior) rev[fill[list(j)[a]]++] = static_cast<int>(j);
  }
  out.points.resize(m);
  out.status.assign(m, EllipsoidStatus::Degenerate);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  int misfit = 0;
#pragma omp parallel num_threads(nthreads) reduction(+ : misfit)
  {
    std::vector<std::pair<NeighborRank, int>> own;
    std::vector<std::pair<NeighborRank, int>> extra;
    Eigen::Matrix3Xd buf(3, 64);
#pragma omp for schedule(dynamic, 256)
    for (std::int64_t a = 0; a < static_cast<std::int64_t>(m); ++a) {
      const std::size_t i = interior[a];
      // kNN(i) in the whole cloud's order: all k loaded (the halo check).
      if (count[i] != k) {
        ++misfit;
        continue;
      }
      own.clear();
      for (int b = 0; b < k; ++b) own.push_back({NeighborRank(), list(i)[b]});
      // extra(i): the reverse neighbours kNN(i) lacks, in the whole cloud's working order.
      extra.clear();
      if (settings.options.symmetrize)
        for (std::size_t e = roff[i]; e < roff[i + 1]; ++e) {
          const int j = rev[e];
          const bool mutual = std::any_of(own.begin(), own.end(), [j](const auto& o) { return o.second == j; });
          if (mutual) continue;
          NeighborRank w;
          w.morton = l.morton[j];
          w.index = points[j].index;
          extra.push_back({w, j});
        }
      std::sort(extra.begin(), extra.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
      const Eigen::Index deg = static_cast<Eigen::Index>(own.size() + extra.size());
      if (deg > buf.cols()) buf.resize(3, std::max<Eigen::Index>(deg, 2 * buf.cols()));
      Eigen::Index c = 0;
      for (const auto& o : own) buf.col(c++) = l.p[o.second];
      for (const auto& o : extra) buf.col(c++) = l.p[o.second];
      EllipsoidEstimate est = estimateCovarianceEllipsoid(l.p[i], buf.leftCols(deg), settings.options);
      out.status[a] = est.status;
      PointEllipsoid& q = out.points[a];
      if (est.status == EllipsoidStatus::Degenerate) {
        q.x = q.y = q.z = nan;
        q.normal_x = q.normal_y = q.normal_z = nan;
        q.t1_x = q.t1_y = q.t1_z = q.t2_x = q.t2_y = q.t2_z = nan;
        q.a1 = q.a2 = q.a3 = nan;
        continue;
      }
      if (settings.reference_normals) {
        const TilePoint& tp = points[i];
        if (est.ellipsoid.normal.dot(Eigen::Vector3d(tp.nx, tp.ny, tp.nz)) < 0.0) est.ellipsoid.flip();
      }
      q = toPointEllipsoid(est.ellipsoid);
    }
  }
  if (misfit > 0)
    throw InvalidInputError(fn + std::to_string(misfit) +
                            " points do not have k neighbours up to their given rank (ranks not of the whole cloud)");
  return out;
}

}  // namespace tiles
}  // namespace pss
