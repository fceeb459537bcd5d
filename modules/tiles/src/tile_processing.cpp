// Exact per-tile work and the halo it needs (tile_processing.h).
#include <pss/tiles/tile_processing.h>

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/morton.h>
#include <pss/common/neighbor_graph.h>
#include <pss/surface/pss_projection.h>

#include "tile_samples.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace pss {
namespace tiles {
namespace {

using internal::distanceKey;

}  // namespace

TileKnn kthDistancesOfTile(const std::vector<TilePoint>& points, const TileGrid& grid, int tile, double halo, int k,
                           const CloudSummary& summary, int threads) {
  return kthDistancesOfTile(points, grid, tile, halo, k, summary, Eigen::Vector3d::Zero(), false, threads);
}

TileKnn kthDistancesOfTile(const std::vector<TilePoint>& points, const TileGrid& grid, int tile, double halo, int k,
                           const CloudSummary& summary, const Eigen::Vector3d& origin, bool last, int threads) {
  if (k < 1) throw InvalidInputError("pss::tiles::kthDistancesOfTile: k must be at least 1");
  TileKnn out;
  const std::size_t n = points.size();
  std::vector<Eigen::Vector3d> p(n);
  for (std::size_t i = 0; i < n; ++i) p[i] = Eigen::Vector3d(points[i].x, points[i].y, points[i].z) - origin;
  const Eigen::Vector3d box_lo = summary.lo - origin;
  const bool everything = grid.coversAll(tile, halo, summary.lo, summary.hi);
  std::vector<std::size_t> interior;
  for (std::size_t i = 0; i < n; ++i)
    if (points[i].interior) interior.push_back(i);
  out.index.resize(interior.size());
  out.kth.assign(interior.size(), 0.0);
  for (std::size_t a = 0; a < interior.size(); ++a) out.index[a] = points[interior[a]].index;
  if (interior.empty()) return out;
  // Too few points to tell: the halo must grow (unless it holds the whole cloud, whose count
  // the caller checked against k).
  if (n <= static_cast<std::size_t>(k)) {
    out.needed_halo = everything ? 0.0 : std::max(2.0 * halo, grid.size);
    if (everything) throw InvalidInputError("pss::tiles::kthDistancesOfTile: k = " + std::to_string(k) +
                                            " needs more than k points, got " + std::to_string(n));
    return out;
  }
  // A few more neighbours than k: they show whether the k-th is unique. The whole cloud's
  // search takes the k smallest (squared distance rounded up to float, position in the Morton
  // order of the whole cloud's box): equal keys are broken by that order, which the whole box
  // (summary) and the input indices reproduce here.
  const int kk = static_cast<int>(std::min<std::size_t>(n - 1, static_cast<std::size_t>(k) + 8));
  const NeighborGraph g = kNearestNeighborGraph(p, kk, threads);
  const double fine = std::max((summary.hi - summary.lo).maxCoeff(), 1e-300) / 1048576.0;
  const int nthreads = detail::threadCount(threads);
  std::vector<double> need(interior.size(), 0.0);
  std::vector<unsigned char> ambiguous(interior.size(), 0);
#pragma omp parallel num_threads(nthreads)
  {
    struct Candidate {
      std::uint32_t key;
      std::uint64_t morton, index;
      int j;
      bool operator<(const Candidate& o) const {
        return key != o.key ? key < o.key : morton != o.morton ? morton < o.morton : index < o.index;
      }
    };
    std::vector<Candidate> c(static_cast<std::size_t>(kk));
#pragma omp for schedule(static)
    for (std::int64_t a = 0; a < static_cast<std::int64_t>(interior.size()); ++a) {
      const std::size_t i = interior[a];
      const int* nb = g.begin(i);
      for (int j = 0; j < kk; ++j) {
        const double d2 = (p[nb[j]] - p[i]).squaredNorm();
        c[j] = {distanceKey(d2), mortonKey(p[nb[j]], box_lo, fine), points[nb[j]].index, nb[j]};
      }
      // The tile's list is the kk smallest by key: complete below the key of its last entry.
      const std::uint32_t last_key = c[kk - 1].key;
      std::sort(c.begin(), c.end());
      double d = 0.0;
      if (last)
        d = (p[c[k - 1].j] - p[i]).norm();  // as pss::medianSampleSpacing
      else
        for (int j = 0; j < k; ++j) d = std::max(d, (p[c[j].j] - p[i]).norm());  // as pss::setupSupports
      out.kth[a] = d;
      if (!everything) {
        double dmax = d;
        for (int j = 0; j < k; ++j) dmax = std::max(dmax, (p[c[j].j] - p[i]).norm());
        need[a] = grid.haloFor(tile, double(points[i].x), double(points[i].y), dmax * (1.0 + kHaloSafety));
      }
      // Samples beyond the list may share the k-th's key and come first in the whole's order.
      if (kk < static_cast<int>(n - 1) && c[k - 1].key == last_key) ambiguous[a] = 1;
    }
  }
  for (std::size_t a = 0; a < interior.size(); ++a) {
    out.needed_halo = std::max(out.needed_halo, need[a]);
    out.ambiguous += ambiguous[a];
  }
  return out;
}

TileProjection projectTile(const std::vector<TilePoint>& points, const TileGrid& grid, int tile, double halo,
                           const TileProjectionSettings& settings, const CloudSummary& summary) {
  TileProjection out;
  const std::size_t n = points.size();
  SurfaceSamples samples = internal::samplesOfTile(points, settings.normals, settings.radius);
  std::vector<std::size_t> interior;
  for (std::size_t i = 0; i < n; ++i)
    if (points[i].interior) interior.push_back(i);
  const std::size_t m = interior.size();
  out.index.resize(m);
  out.points.resize(m);
  out.curvatures.resize(m);
  out.status.assign(m, PointStatus::InvalidInput);
  out.iterations.assign(m, 0);
  out.fallback.assign(m, 0);
  for (std::size_t a = 0; a < m; ++a) out.index[a] = points[interior[a]].index;
  if (m == 0) return out;
  const PointSetSurface surface(samples, settings.surface);
  const bool everything = grid.coversAll(tile, halo, summary.lo, summary.hi);
  const int threads = detail::threadCount(settings.surface.threads);
  std::vector<double> need(m, 0.0);
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
  for (std::int64_t a = 0; a < static_cast<std::int64_t>(m); ++a) {
    const TilePoint& tp = points[interior[a]];
    const Eigen::Vector3d x(tp.x, tp.y, tp.z);
    const ProjectionResult r = surface.project(x, settings.projection);
    out.status[a] = r.status;
    out.iterations[a] = r.iterations;
    out.fallback[a] = r.used_fallback && r.ok();
    detail::storeProjection(r, settings.projection.compute_curvature, out.points[a], out.curvatures[a]);
    if (!everything) {
      const double d = r.reach * (1.0 + kHaloSafety);
      need[a] = grid.haloFor(tile, x.x(), x.y(), std::isfinite(d) ? d : HUGE_VAL);
    }
  }
  for (double v : need) out.needed_halo = std::max(out.needed_halo, v);
  return out;
}

}  // namespace tiles
}  // namespace pss
