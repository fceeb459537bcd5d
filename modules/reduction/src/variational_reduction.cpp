// The Lloyd loop of the proxy reduction: seeding, partition <-> refit rounds, batched
// insertion at the worst regions and teleportation (seed 8.3.2, math.md section 8).
#include "reduction_internal.h"

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/symmetric_eigen.h>

#include <pcl/console/print.h>

#include <Eigen/Geometry>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <string>

namespace pss {

const char* toString(ReductionStop s) {
  switch (s) {
    case ReductionStop::TargetCount: return "target count";
    case ReductionStop::TargetError: return "target error";
    case ReductionStop::ProxyLimit: return "proxy limit";
  }
  return "unknown";
}

const char* toString(LloydStop s) {
  switch (s) {
    case LloydStop::Stable: return "stable";
    case LloydStop::SmallDrop: return "small drop";
    case LloydStop::EnergyRose: return "energy rose";
    case LloydStop::MaxIterations: return "max iterations";
  }
  return "unknown";
}

namespace {

using detail::LoopState;
using detail::RegionStats;

void checkOptions(const ReductionPoints& points, const ProxyReductionOptions& o) {
  const std::string fn = "reduceProxies: ";
  const std::size_t n = points.size();
  if (n < 4) throw InvalidInputError(fn + "needs at least 4 points, got " + std::to_string(n));
  if (points.normals.size() != n || points.areas.size() != n || points.graph.size() != n)
    throw InvalidInputError(fn + "normals, areas and graph must have one entry per point (use prepareReductionPoints)");
  if (o.target_count < 0 || static_cast<std::size_t>(o.target_count) > n)
    throw InvalidInputError(fn + "target_count = " + std::to_string(o.target_count) + " must be in [1, " +
                            std::to_string(n) + "] (the point count)");
  if (!(o.target_error >= 0.0) || !std::isfinite(o.target_error))
    throw InvalidInputError(fn + "target_error = " + detail::formatNumber(o.target_error) + " must be finite and >= 0");
  if (o.target_count == 0 && o.target_error == 0.0)
    throw InvalidInputError(fn + "target_count = 0 and target_error = 0: set a positive target count or error");
  auto need = [&](bool ok, const std::string& what) {
    if (!ok) throw InvalidInputError(fn + what);
  };
  need(o.lambda >= 0.0 && std::isfinite(o.lambda), "lambda = " + detail::formatNumber(o.lambda) + " must be >= 0");
  need(o.overlap >= 1.0 && std::isfinite(o.overlap), "overlap = " + detail::formatNumber(o.overlap) + " must be >= 1");
  need(o.normal_axis_ratio > 0.0 && std::isfinite(o.normal_axis_ratio),
       "normal_axis_ratio = " + detail::formatNumber(o.normal_axis_ratio) + " must be positive");
  need(o.normal_margin >= 0.0, "normal_margin = " + detail::formatNumber(o.normal_margin) + " must be >= 0");
  need(o.growth > 1.0 && std::isfinite(o.growth), "growth = " + detail::formatNumber(o.growth) + " must be above 1");
  need(o.initial_proxies >= 1, "initial_proxies = " + std::to_string(o.initial_proxies) + " must be at least 1");
  need(o.round_iterations >= 1, "round_iterations = " + std::to_string(o.round_iterations) + " must be at least 1");
  need(o.max_iterations >= 1, "max_iterations = " + std::to_string(o.max_iterations) + " must be at least 1");
  need(o.min_energy_drop >= 0.0, "min_energy_drop = " + detail::formatNumber(o.min_energy_drop) + " must be >= 0");
  need(o.teleport >= 0, "teleport = " + std::to_string(o.teleport) + " must be >= 0");
  need(o.max_coverage_scale >= 1.0, "max_coverage_scale = " + detail::formatNumber(o.max_coverage_scale) + " must be >= 1");
  need(o.min_coverage >= 0, "min_coverage = " + std::to_string(o.min_coverage) + " must be >= 0");
  need(o.max_proxies >= 0, "max_proxies = " + std::to_string(o.max_proxies) + " must be >= 0");
}

/** Refits every proxy from the partition and measures its region (parallel over proxies;
 *  each region is summed in index order, so nothing depends on the thread count). */
void refitAll(const ReductionPoints& points, const ProxyReductionOptions& o, const std::vector<int>& labels,
              std::vector<ProxyShape>& proxies, std::vector<RegionStats>& stats, int threads) {
  const std::size_t K = proxies.size();
  const detail::RegionIndex regions(labels, K);
  stats.assign(K, RegionStats());
  const long count = static_cast<long>(K);
#pragma omp parallel num_threads(threads)
  {
    std::vector<int> stamp(points.size(), -1), region, plus;
#pragma omp for schedule(dynamic, 16)
    for (long j = 0; j < count; ++j) {
      if (regions.size(j) == 0) continue;
      detail::regionPlus(points, regions, j, stamp, static_cast<int>(j), region, plus);
      proxies[j] = ProxyShape(refitProxy(points, region, plus, proxies[j].ellipsoid, o));
      RegionStats& s = stats[j];
      const Ellipsoid& e = proxies[j].ellipsoid;
      double best = std::numeric_limits<double>::infinity(), worst = -1.0, area = 0.0;
      for (int i : region) {
        const double c = assignmentCost(points.positions[i], points.normals[i], points.areas[i], proxies[j], o.lambda);
        const double a = points.areas[i];
        const double h = e.normal.dot(points.positions[i] - e.center);
        s.cost += c;
        s.energy += a * (points.normals[i] - e.normal).squaredNorm();
        s.l2 += a * h * h;
        s.distance += a * std::abs(h);
        area += a;
        const double w = o.rank_weight == RankWeight::Points ? 1.0 : a;
        s.l1 += w * std::abs(h);
        s.weight += w;
        if (c < best) best = c, s.best = i;
        if (c >= worst) worst = c, s.worst = i;  // ties: the last, so that worst != best in a region of equal costs
      }
      s.distance /= area;
      // The split site: the point farthest from the centre among those within three mean
      // distances of the plane (the farthest of all, or the farthest from the plane, is
      // mostly an outlier, and a proxy there keeps a region of a few outliers).
      const double inlier = 3.0 * s.distance;
      double far = -1.0;
      for (int i : region) {
        const Eigen::Vector3d u = points.positions[i] - e.center;
        if (std::abs(e.normal.dot(u)) > inlier) continue;
        const double r2 = u.squaredNorm();
        if (r2 > far) far = r2, s.farthest = i;
      }
      s.size = region.size();
    }
  }
}

double totalEnergy(const std::vector<RegionStats>& stats) {
  double e = 0.0;
  for (const RegionStats& s : stats) e += s.energy;
  return e;
}

/** One Lloyd round of at most \a iterations partition + refit steps. */
LloydStop lloydRound(const ReductionPoints& points, const ProxyReductionOptions& o, LoopState& st, int iterations,
                     ProxyReductionResult& res, int threads) {
  bool comparable = false;  // st.energy belongs to the current proxy count
  for (int it = 0; it < iterations; ++it) {
    double t0 = omp_get_wtime();
    std::vector<int> labels = floodRegions(points, st.proxies, st.seeds, o.lambda, threads);
    const double t1 = omp_get_wtime();
    std::vector<ProxyShape> proxies = st.proxies;
    std::vector<RegionStats> stats;
    refitAll(points, o, labels, proxies, stats, threads);
    res.flood_seconds += t1 - t0;
    res.refit_seconds += omp_get_wtime() - t1;
    const double energy = totalEnergy(stats);
    if (comparable && energy > st.energy) return LloydStop::EnergyRose;  // keep the previous state
    const bool changed = labels != st.labels;
    const double previous = st.energy;
    st.labels = std::move(labels);
    st.proxies = std::move(proxies);
    st.stats = std::move(stats);
    st.energy = energy;
    for (std::size_t j = 0; j < st.proxies.size(); ++j) st.seeds[j] = st.stats[j].best;
    res.energy.push_back(energy);
    res.proxy_counts.push_back(static_cast<int>(st.proxies.size()));
    ++res.iterations;
    if (!changed) return LloydStop::Stable;
    if (comparable && previous - energy <= o.min_energy_drop * previous) return LloydStop::SmallDrop;
    comparable = true;
  }
  return LloydStop::MaxIterations;
}

double maxRegionError(const LoopState& st) {
  double m = 0.0;
  for (const RegionStats& s : st.stats) m = std::max(m, s.distance);
  return m;
}


/** Enlarges proxies (all three half-axes by one factor) until every point lies inside at
 *  least o.min_coverage of them: the surface needs that many samples in support
 *  (SurfaceOptions::min_neighbors). Each point asks this of its nearest proxies by elliptical
 *  distance among its region's proxy and the adjacent regions' (two rings where one has too
 *  few); each proxy takes the largest factor asked of it. */
void enforceCoverage(const ReductionPoints& points, const ProxyReductionOptions& o, LoopState& st, int threads) {
  const std::size_t K = st.proxies.size(), n = points.size();
  const std::size_t m = std::min<std::size_t>(static_cast<std::size_t>(o.min_coverage), K);
  if (m == 0) return;
  const detail::RegionIndex regions(st.labels, K);
  std::vector<std::vector<int>> adjacent(K);
  const long kc = static_cast<long>(K);
#pragma omp parallel for schedule(dynamic, 16) num_threads(threads)
  for (long j = 0; j < kc; ++j) {
    std::vector<int>& adj = adjacent[j];
    for (int a = regions.offsets[j]; a < regions.offsets[j + 1]; ++a) {
      const int i = regions.members[a];
      for (const int* b = points.graph.begin(i); b != points.graph.end(i); ++b)
        if (st.labels[*b] != j) adj.push_back(st.labels[*b]);
    }
    std::sort(adj.begin(), adj.end());
    adj.erase(std::unique(adj.begin(), adj.end()), adj.end());
  }
  std::vector<float> ask(n * m, 0.0f);
  std::vector<int> asked(n * m, -1);
  const long count = static_cast<long>(n);
#pragma omp parallel num_threads(threads)
  {
    std::vector<std::pair<double, int>> cand;
    std::vector<int> ids;
#pragma omp for schedule(dynamic, 1024)
    for (long i = 0; i < count; ++i) {
      const int l = st.labels[i];
      ids.assign(1, l);
      ids.insert(ids.end(), adjacent[l].begin(), adjacent[l].end());
      if (ids.size() < m + 2)
        for (int a : adjacent[l]) ids.insert(ids.end(), adjacent[a].begin(), adjacent[a].end());
      std::sort(ids.begin(), ids.end());
      ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
      cand.clear();
      for (int j : ids)
        cand.emplace_back((st.proxies[j].inverse * (points.positions[i] - st.proxies[j].ellipsoid.center)).norm(), j);
      const std::size_t take = std::min(m, cand.size());
      std::partial_sort(cand.begin(), cand.begin() + take, cand.end());
      for (std::size_t q = 0; q < take; ++q) {
        ask[i * m + q] = static_cast<float>(cand[q].first);
        asked[i * m + q] = cand[q].second;
      }
    }
  }
  std::vector<double> scale(K, 1.0);
  const double margin = 1.02;  // strictly inside, also after rounding to float in the output
  for (std::size_t a = 0; a < n * m; ++a)
    if (asked[a] >= 0) scale[asked[a]] = std::max(scale[asked[a]], margin * ask[a]);
  // At most doubled: where four proxies lie farther apart than that (sparse parts, thin
  // strips), the points stay with fewer supports rather than under a few huge ones.
  for (double& v : scale) v = std::min(v, o.max_coverage_scale);
  for (std::size_t j = 0; j < K; ++j) {
    if (scale[j] <= 1.0) continue;
    Ellipsoid e = st.proxies[j].ellipsoid;
    e.a1 *= scale[j];
    e.a2 *= scale[j];
    e.a3 *= scale[j];
    st.proxies[j] = ProxyShape(e);
  }
}

}  // namespace

ProxyReductionResult reduceProxies(const ReductionPoints& points, const ProxyReductionOptions& o) {
  checkOptions(points, o);
  const int threads = detail::threadCount(o.threads);
  const std::size_t n = points.size();
  std::size_t components = 0;
  graphComponents(points.graph, components);
  const bool by_error = o.target_error > 0.0;
  std::size_t cap = o.target_count > 0 ? static_cast<std::size_t>(o.target_count)
                                       : (o.max_proxies > 0 ? static_cast<std::size_t>(o.max_proxies) : n / 10);
  cap = std::min(n, std::max(cap, std::size_t(1)));
  if (cap < components) {
    PCL_WARN("[pss::reduceProxies] %zu connected components need %zu proxies, more than the target %zu\n", components,
             components, cap);
    cap = components;
  }
  ProxyReductionResult res;
  res.components = components;
  LoopState st;
  // One proxy per component and initial_proxies - 1 more (farthest-point or random): a scan with
  // many small components of stray points still gets initial_proxies in its big ones.
  detail::seedProxies(points, o, std::min(cap, components + static_cast<std::size_t>(o.initial_proxies) - 1), st, threads);
  double total_weight = static_cast<double>(n);
  if (o.rank_weight == RankWeight::Area) total_weight = std::accumulate(points.areas.begin(), points.areas.end(), 0.0);
  const double mean_weight = o.target_count > 0 ? total_weight / static_cast<double>(cap) : 0.0;
  bool polished = false;
  for (;;) {
    const bool last = st.proxies.size() >= cap;
    res.last_lloyd = lloydRound(points, o, st, last ? o.max_iterations : o.round_iterations, res, threads);
    ++res.rounds;
    if (by_error && maxRegionError(st) <= o.target_error) {
      if (!polished && !last) {  // converge this count, then check again
        res.last_lloyd = lloydRound(points, o, st, o.max_iterations, res, threads);
        polished = true;
      }
      if (maxRegionError(st) <= o.target_error) {
        res.stop = ReductionStop::TargetError;
        break;
      }
    }
    if (last) {
      res.stop = by_error && o.target_count == 0 ? ReductionStop::ProxyLimit : ReductionStop::TargetCount;
      break;
    }
    const std::size_t K = st.proxies.size();
    const std::size_t batch = std::min(
        cap - K, std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(K * (o.growth - 1.0)))));
    if (detail::insertProxies(points, o, st, batch, detail::splitCandidates(o, st, mean_weight),
                              o.max_region_size * mean_weight, threads) == 0) {
      res.stop = ReductionStop::ProxyLimit;
      break;
    }
    polished = false;
  }
  // The errors are those of the Lloyd loop's proxies; the enlargement changes only the supports.
  for (const RegionStats& s : st.stats) {
    res.l21_error += s.energy;
    res.l2_error += s.l2;
  }
  res.max_region_error = maxRegionError(st);
  enforceCoverage(points, o, st, threads);
  if (points.order.empty()) {
    res.labels = st.labels;
  } else {
    res.labels.resize(n);
    for (std::size_t w = 0; w < n; ++w) res.labels[points.order[w]] = st.labels[w];
  }
  res.proxies.reserve(st.proxies.size());
  for (const ProxyShape& p : st.proxies) res.proxies.push_back(p.ellipsoid);
  return res;
}

ProxyReductionResult reduceProxies(const std::vector<Eigen::Vector3d>& positions,
                                   const std::vector<Eigen::Vector3d>& normals, const ProxyReductionOptions& options) {
  const double t0 = omp_get_wtime();
  const ReductionPoints points = prepareReductionPoints(positions, normals, options);
  const double t1 = omp_get_wtime();
  ProxyReductionResult r = reduceProxies(points, options);
  r.prepare_seconds = t1 - t0;
  r.estimated_normals = normals.empty();
  return r;
}

}  // namespace pss
