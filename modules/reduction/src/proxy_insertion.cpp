// Where the proxy reduction puts its proxies: the first round's seeds, the split candidates
// of an insertion round, their share of the batch and their sites, and teleportation (seed
// 8.3.2, math.md section 8).
#include "reduction_internal.h"

#include <pss/common/exceptions.h>
#include <pss/common/symmetric_eigen.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

namespace pss {
namespace detail {
namespace {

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

/** How many new proxies each candidate region gets out of \a add: one at a time to the region
 *  of the largest value / (children + 1)^2 (the error of a region split into m pieces falls
 *  about as 1/m^2 for a curvature-bound distance error), oversized regions first while their
 *  area per piece is above the limit. Returns the count per candidate. */
std::vector<int> allocateChildren(const std::vector<SplitCandidate>& order, const std::vector<RegionStats>& stats,
                                  std::size_t add, double size_limit) {
  std::vector<int> children(order.size(), 0);
  auto tier = [&](std::size_t q) {
    return order[q].tier == 1 && stats[order[q].region].weight / (children[q] + 1.0) > size_limit ? 1 : 0;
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
void splitSites(const ReductionPoints& points, const RegionIndex& regions, int j, const RegionStats& s,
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

}  // namespace

/** First proxies: at least one per component, FarthestPoint or Random. */
void seedProxies(const ReductionPoints& points, const ProxyReductionOptions& o, std::size_t count, LoopState& st,
                 int threads) {
  const std::size_t n = points.size();
  std::size_t components = 0;
  const std::vector<int> comp = graphComponents(points.graph, components);
  const RegionIndex members(comp, components);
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

/** The split candidates of an insertion round: with an error target the regions above it by
 *  mean distance; with a count target first the regions larger than max_region_area x the mean
 *  region area at the target count (split at their point farthest from the centre: one proxy
 *  for a whole wall leaves its points with too few samples in support and pulls the surface of
 *  everything its huge support reaches), then every region by ProxyInsertion. Regions of one
 *  point, or whose split site is their flooding seed, cannot be split. */
std::vector<SplitCandidate> splitCandidates(const ProxyReductionOptions& o, const LoopState& st, double mean_weight) {
  std::vector<SplitCandidate> c;
  const bool by_error = o.target_error > 0.0;
  for (std::size_t j = 0; j < st.stats.size(); ++j) {
    const RegionStats& s = st.stats[j];
    if (s.size < 2) continue;
    SplitCandidate q;
    q.region = static_cast<int>(j);
    if (o.max_region_size > 0.0 && mean_weight > 0.0 && s.weight > o.max_region_size * mean_weight) {
      q.tier = 1;
      q.value = s.weight;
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

/** Adds up to \a add proxies at the split sites of the candidates (several per region where
 *  one region holds much of the error: one per region and round would let a region of the
 *  first round be split into at most 2^rounds pieces), and moves o.teleport proxies of the
 *  cheapest regions (by the candidates' measure) to the next candidates. Returns the number
 *  added. */
std::size_t insertProxies(const ReductionPoints& points, const ProxyReductionOptions& o, LoopState& st, std::size_t add,
                          const std::vector<SplitCandidate>& order, double size_limit, int threads) {
  const std::size_t K = st.proxies.size();
  const std::vector<int> children = allocateChildren(order, st.stats, add, size_limit);
  const RegionIndex regions(st.labels, K);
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

}  // namespace detail
}  // namespace pss
