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
#include <random>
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

/** What the loop knows about one region under its current proxy. */
struct RegionStats {
  double cost = 0.0;       ///< sum of E(i, j)
  double energy = 0.0;     ///< L^{2,1}: sum A_i ||n_i - N_j||^2
  double l2 = 0.0;         ///< sum A_i (N_j . u)^2
  double distance = 0.0;   ///< area-weighted mean |N_j . u|
  int best = -1;           ///< argmin E(i, j): the flooding seed
  int worst = -1;          ///< argmax E(i, j): where a new proxy goes (ProxyInsertion::Energy)
  int farthest = -1;       ///< argmax ||u|| over the points within 3 x distance of the plane: where a new proxy goes
  double l1 = 0.0;         ///< sum A_i |N_j . u| (the rank of ProxyInsertion::Distance)
  double area = 0.0;       ///< sum A_i
  std::size_t size = 0;
};

/** Proxies, their flooding seeds, the partition and its statistics. */
struct LoopState {
  std::vector<ProxyShape> proxies;
  std::vector<int> seeds;
  std::vector<int> labels;
  std::vector<RegionStats> stats;
  double energy = std::numeric_limits<double>::infinity();
};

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
        if (c < best) best = c, s.best = i;
        if (c >= worst) worst = c, s.worst = i;  // ties: the last, so that worst != best in a region of equal costs
      }
      s.l1 = s.distance;
      s.area = area;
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

/** A new proxy at point \a i: the shape of the region's proxy, tangential axes halved in area. */
ProxyShape childProxy(const ReductionPoints& points, int i, const Ellipsoid& parent) {
  Ellipsoid e = parent;
  e.center = points.positions[i];
  // The mean normal of the seed's graph neighbourhood: a single noisy normal would lose every
  // point to the parent's region mean in the first flooding, and the child would starve.
  Eigen::Vector3d m = points.areas[i] * points.normals[i];
  for (const int* a = points.graph.begin(i); a != points.graph.end(i); ++a) m += points.areas[*a] * points.normals[*a];
  e.normal = m.norm() > 0.0 ? Eigen::Vector3d(m.normalized()) : points.normals[i];
  Eigen::Vector3d t1 = parent.t1 - e.normal * e.normal.dot(parent.t1);
  if (t1.norm() < 1e-6) {
    Eigen::Vector3d b;
    orthonormalFrame(e.normal, t1, b);
  }
  e.t1 = t1.normalized();
  e.t2 = e.normal.cross(e.t1);
  e.a1 = parent.a1 / std::sqrt(2.0);
  e.a2 = std::min(e.a1, parent.a2 / std::sqrt(2.0));
  return ProxyShape(e);
}

/** First proxies: at least one per component, FarthestPoint or Random. */
void seedProxies(const ReductionPoints& points, const ProxyReductionOptions& o, std::size_t count, LoopState& st,
                 int threads) {
  const std::size_t n = points.size();
  std::size_t components = 0;
  const std::vector<int> comp = graphComponents(points.graph, components);
  const detail::RegionIndex members(comp, components);
  std::vector<int> seeds;
  std::vector<char> taken(n, 0);
  if (o.seeding == ProxySeeding::Random) {
    std::mt19937_64 rng(o.seed);
    for (std::size_t c = 0; c < components; ++c) seeds.push_back(members.members[members.offsets[c] + rng() % members.size(c)]);
    for (int s : seeds) taken[s] = 1;
    while (seeds.size() < count) {
      const int s = static_cast<int>(rng() % n);
      if (!taken[s]) taken[s] = 1, seeds.push_back(s);
    }
  } else {
    // Distance to the nearest seed of the same component (seeds elsewhere do not count).
    std::vector<double> d2(n, std::numeric_limits<double>::infinity());
    auto update = [&](int s) {
      const long b = members.offsets[comp[s]], e = members.offsets[comp[s] + 1];
#pragma omp parallel for schedule(static) num_threads(threads)
      for (long a = b; a < e; ++a) {
        const int i = members.members[a];
        d2[i] = std::min(d2[i], (points.positions[i] - points.positions[s]).squaredNorm());
      }
    };
    for (std::size_t c = 0; c < components; ++c) {
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (int a = members.offsets[c]; a < members.offsets[c + 1]; ++a) centroid += points.positions[members.members[a]];
      centroid /= static_cast<double>(members.size(c));
      int far = -1;
      double best = -1.0;
      for (int a = members.offsets[c]; a < members.offsets[c + 1]; ++a) {
        const int i = members.members[a];
        const double d = (points.positions[i] - centroid).squaredNorm();
        if (d > best) best = d, far = i;
      }
      seeds.push_back(far);
      update(far);
    }
    while (seeds.size() < count) {
      int far = -1;
      double best = 0.0;
      for (std::size_t i = 0; i < n; ++i)
        if (d2[i] > best) best = d2[i], far = static_cast<int>(i);
      if (far < 0) break;  // every point is a seed
      seeds.push_back(far);
      update(far);
    }
  }
  double area = 0.0;
  for (double a : points.areas) area += a;
  const double r = o.overlap * std::sqrt(area / (M_PI * static_cast<double>(seeds.size())));
  st.seeds = seeds;
  st.proxies.clear();
  for (int s : seeds) {
    Ellipsoid e;
    e.center = points.positions[s];
    e.normal = points.normals[s];
    orthonormalFrame(e.normal, e.t1, e.t2);
    e.a1 = e.a2 = e.a3 = r;
    st.proxies.emplace_back(e);
  }
}

/** A region that may get a new proxy: ordered by tier (oversized regions first), then value. */
struct SplitCandidate {
  int region = -1;
  int tier = 0;
  double value = 0.0;
  int site = -1;  ///< the point that seeds the new proxy
  bool operator<(const SplitCandidate& o) const {
    return tier != o.tier ? tier > o.tier : (value != o.value ? value > o.value : region < o.region);
  }
};

/** The split candidates of an insertion round: with an error target the regions above it by
 *  mean distance; with a count target first the regions larger than max_region_area x the mean
 *  region area at the target count (split at their point farthest from the centre: one proxy
 *  for a whole wall leaves its points with too few samples in support and pulls the surface of
 *  everything its huge support reaches), then every region by ProxyInsertion. Regions of one
 *  point, or whose split site is their flooding seed, cannot be split. */
std::vector<SplitCandidate> splitCandidates(const ProxyReductionOptions& o, const LoopState& st, double mean_area) {
  std::vector<SplitCandidate> c;
  const bool by_error = o.target_error > 0.0;
  for (std::size_t j = 0; j < st.stats.size(); ++j) {
    const RegionStats& s = st.stats[j];
    if (s.size < 2) continue;
    SplitCandidate q;
    q.region = static_cast<int>(j);
    if (o.max_region_area > 0.0 && mean_area > 0.0 && s.area > o.max_region_area * mean_area) {
      q.tier = 1;
      q.value = s.area;
      q.site = s.farthest;
    } else if (by_error) {
      if (!(s.distance > o.target_error)) continue;
      q.value = s.distance;
      q.site = s.farthest;
    } else {
      q.value = o.insertion == ProxyInsertion::Distance ? s.l1 : s.cost;
      q.site = o.insertion == ProxyInsertion::Distance ? s.farthest : s.worst;
    }
    if (q.site < 0 || q.site == s.best || !(q.value > 0.0)) continue;
    c.push_back(q);
  }
  std::sort(c.begin(), c.end());
  return c;
}

/** How many new proxies each candidate region gets out of \a add: one at a time to the region
 *  of the largest value / (children + 1)^2 (the error of a region split into m pieces falls
 *  about as 1/m^2 for a curvature-bound distance error), oversized regions first while their
 *  area per piece is above the limit. Returns the count per candidate. */
std::vector<int> allocateChildren(const std::vector<SplitCandidate>& order, const std::vector<RegionStats>& stats,
                                  std::size_t add, double area_limit) {
  std::vector<int> children(order.size(), 0);
  auto tier = [&](std::size_t q) {
    return order[q].tier == 1 && stats[order[q].region].area / (children[q] + 1.0) > area_limit ? 1 : 0;
  };
  auto key = [&](std::size_t q) {
    const double m = children[q] + 1.0;
    return std::make_pair(tier(q), order[q].value / (m * m));
  };
  // A max-heap of (tier, value, -candidate): deterministic ties by candidate order.
  std::vector<std::pair<std::pair<int, double>, long>> heap;
  for (std::size_t q = 0; q < order.size(); ++q) heap.push_back({key(q), -static_cast<long>(q)});
  std::make_heap(heap.begin(), heap.end());
  for (std::size_t n = 0; n < add && !heap.empty(); ++n) {
    std::pop_heap(heap.begin(), heap.end());
    const std::size_t q = static_cast<std::size_t>(-heap.back().second);
    heap.pop_back();
    ++children[q];
    if (static_cast<std::size_t>(children[q]) + 1 < stats[order[q].region].size) {
      heap.push_back({key(q), -static_cast<long>(q)});
      std::push_heap(heap.begin(), heap.end());
    }
  }
  return children;
}

/** Split sites of one region for \a m new proxies: its first site, then farthest-point
 *  sampling over the region's inliers (within three mean distances of the plane) from the
 *  region's seed and the sites so far. */
void splitSites(const ReductionPoints& points, const detail::RegionIndex& regions, int j, const RegionStats& s,
                const Ellipsoid& e, int first, int m, std::vector<int>& sites, std::vector<double>& d2) {
  sites.assign(1, first);
  if (m <= 1) return;
  const int b = regions.offsets[j], n = static_cast<int>(regions.size(j));
  const double inlier = 3.0 * s.distance;
  d2.assign(n, std::numeric_limits<double>::infinity());
  auto update = [&](int site) {
    for (int q = 0; q < n; ++q) {
      const int i = regions.members[b + q];
      d2[q] = std::min(d2[q], (points.positions[i] - points.positions[site]).squaredNorm());
    }
  };
  update(s.best);
  update(first);
  while (static_cast<int>(sites.size()) < m) {
    int far = -1;
    double best = 0.0;
    for (int q = 0; q < n; ++q) {
      const int i = regions.members[b + q];
      if (d2[q] > best && std::abs(e.normal.dot(points.positions[i] - e.center)) <= inlier) best = d2[q], far = i;
    }
    if (far < 0) break;
    sites.push_back(far);
    update(far);
  }
}

/** Adds up to \a add proxies at the split sites of the candidates (several per region where
 *  one region holds much of the error: one per region and round would let a region of the
 *  first round be split into at most 2^rounds pieces), and moves o.teleport proxies of the
 *  cheapest regions (by the candidates' measure) to the next candidates. Returns the number
 *  added. */
std::size_t insertProxies(const ReductionPoints& points, const ProxyReductionOptions& o, LoopState& st, std::size_t add,
                          const std::vector<SplitCandidate>& order, double area_limit, int threads) {
  const std::size_t K = st.proxies.size();
  const std::vector<int> children = allocateChildren(order, st.stats, add, area_limit);
  const detail::RegionIndex regions(st.labels, K);
  std::vector<std::vector<int>> sites(order.size());
  const long count = static_cast<long>(order.size());
#pragma omp parallel num_threads(threads)
  {
    std::vector<double> d2;
#pragma omp for schedule(dynamic, 1)
    for (long q = 0; q < count; ++q) {
      if (children[q] == 0) continue;
      const int j = order[q].region;
      splitSites(points, regions, j, st.stats[j], st.proxies[j].ellipsoid, order[q].site, children[q], sites[q], d2);
    }
  }
  std::size_t added = 0;
  std::vector<char> used(K, 0);
  for (std::size_t q = 0; q < order.size(); ++q) {
    if (sites[q].empty()) continue;
    used[order[q].region] = 1;
    for (int site : sites[q]) {
      st.proxies.push_back(childProxy(points, site, st.proxies[order[q].region].ellipsoid));
      st.seeds.push_back(site);
      ++added;
    }
  }
  if (o.teleport == 0) return added;
  // Teleportation (VSA): the cheapest regions give their proxy to the next candidates.
  std::vector<int> cheap(K);
  std::iota(cheap.begin(), cheap.end(), 0);
  auto measure = [&](int j) { return o.insertion == ProxyInsertion::Distance ? st.stats[j].l1 : st.stats[j].cost; };
  std::stable_sort(cheap.begin(), cheap.end(), [&](int a, int b) { return measure(a) < measure(b); });
  std::size_t c = 0;
  int moved = 0;
  for (std::size_t q = 0; q < order.size() && moved < o.teleport; ++q) {
    const int to = order[q].region;
    if (used[to]) continue;
    while (c < K && used[cheap[c]]) ++c;
    if (c >= K) break;
    const int from = cheap[c];
    if (!(measure(from) < measure(to))) break;
    used[from] = used[to] = 1;
    st.proxies[from] = childProxy(points, order[q].site, st.proxies[to].ellipsoid);
    st.seeds[from] = order[q].site;
    ++moved;
  }
  return added;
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
  seedProxies(points, o, std::min(cap, components + static_cast<std::size_t>(o.initial_proxies) - 1), st, threads);
  double total_area = 0.0;
  for (double a : points.areas) total_area += a;
  const double mean_area = o.target_count > 0 ? total_area / static_cast<double>(cap) : 0.0;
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
    if (insertProxies(points, o, st, batch, splitCandidates(o, st, mean_area), o.max_region_area * mean_area, threads) == 0) {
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
