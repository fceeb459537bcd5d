// VSA flooding over the symmetrised kNN graph and the graph's connected components
// (seed 8.3.2, math.md section 8).
#include "reduction_internal.h"

#include <pss/common/exceptions.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

namespace pss {
namespace {

/** The cost levels of the flooding: theta_l = 2^(l - 10) for l < kLevels - 1 (1e-3 to 8: a
 *  normal deviation of 1.8 degrees to beyond opposite normals), the last level unbounded. */
constexpr int kLevels = 15;
constexpr std::size_t kChunk = 2048;  ///< fresh points per chunk of the parallel neighbour collection

/** An offer of proxy \a proxy to an unlabelled point at cost \a cost. */
struct Offer {
  int point;
  int proxy;
  float cost;
};

int levelOf(float key) {
  int l = 0;
  float theta = 1.0f / 1024.0f;
  while (l < kLevels - 1 && key > theta) ++l, theta *= 2.0f;
  return l;
}

}  // namespace

std::vector<int> floodRegions(const ReductionPoints& points, const std::vector<ProxyShape>& proxies,
                              const std::vector<int>& seeds, double lambda, int threads) {
  const std::size_t n = points.size();
  if (seeds.size() != proxies.size())
    throw InvalidInputError("floodRegions: " + std::to_string(seeds.size()) + " seeds for " +
                            std::to_string(proxies.size()) + " proxies");
  std::vector<int> labels(n, -1);
  for (std::size_t j = 0; j < seeds.size(); ++j) {
    const int s = seeds[j];
    if (s < 0 || static_cast<std::size_t>(s) >= n)
      throw InvalidInputError("floodRegions: seed " + std::to_string(s) + " of proxy " + std::to_string(j) +
                              " is not a point index");
    if (labels[s] >= 0)
      throw InvalidInputError("floodRegions: point " + std::to_string(s) + " seeds proxies " +
                              std::to_string(labels[s]) + " and " + std::to_string(j));
    labels[s] = static_cast<int>(j);
  }
  // Per point: the round it was labelled in, its best offer so far (cost, proxy), and the
  // last round it was touched in (to list each touched point once).
  std::vector<int> labelled_in(n, -1), touched_in(n, -1), offer_proxy(n, -1);
  std::vector<float> offer(n, std::numeric_limits<float>::infinity());
  std::vector<std::vector<int>> buckets(kLevels);
  std::vector<int> fresh(seeds.begin(), seeds.end()), touched;
  std::vector<std::vector<Offer>> candidates;
  for (int s : seeds) labelled_in[s] = 0;
  int level = 0;
  for (int round = 0;; ++round) {
    // Every unlabelled neighbour of the points labelled in this round, once, in index order:
    // the rings of all regions grow at once, so a round's points are spread over the whole
    // cloud, and in index (Morton) order the walk over them runs through memory in one pass.
    std::sort(fresh.begin(), fresh.end());
    // Offers in fixed chunks of the fresh points (parallel): the cost of each unlabelled
    // neighbour to the fresh point's proxy (once per run of the same pair). Then merged in
    // chunk order (serial): the least (cost, proxy) per point, which no order changes, so
    // any thread count gives the same offers.
    const long chunks = static_cast<long>((fresh.size() + kChunk - 1) / kChunk);
    if (static_cast<long>(candidates.size()) < chunks) candidates.resize(chunks);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads) if (chunks > 1)
    for (long c = 0; c < chunks; ++c) {
      std::vector<Offer>& out = candidates[c];
      out.clear();
      const std::size_t e = std::min(fresh.size(), static_cast<std::size_t>(c + 1) * kChunk);
      for (std::size_t q = static_cast<std::size_t>(c) * kChunk; q < e; ++q) {
        const int a = fresh[q], j = labels[a];
        for (const int* b = points.graph.begin(a); b != points.graph.end(a); ++b) {
          if (labels[*b] >= 0) continue;
          if (!out.empty() && out.back().point == *b && out.back().proxy == j) continue;
          out.push_back({*b, j,
                         static_cast<float>(assignmentCost(points.positions[*b], points.normals[*b], 1.0, proxies[j], lambda))});
        }
      }
    }
    touched.clear();
    for (long c = 0; c < chunks; ++c)
      for (const Offer& o : candidates[c]) {
        const int i = o.point;
        if (touched_in[i] != round) touched_in[i] = round, touched.push_back(i);
        if (o.cost < offer[i] || (o.cost == offer[i] && o.proxy < offer_proxy[i])) offer[i] = o.cost, offer_proxy[i] = o.proxy;
      }
    for (int i : touched) buckets[std::max(level, levelOf(offer[i]))].push_back(i);
    // The next round labels every waiting point of the lowest level that has one: within a
    // level the regions grow a ring at a time, the levels keep the order of VSA's queue.
    fresh.clear();
    for (; level < kLevels && fresh.empty(); ++level) {
      for (int i : buckets[level])
        if (labels[i] < 0 && labelled_in[i] != round + 1) labelled_in[i] = round + 1, fresh.push_back(i);
      buckets[level].clear();
      if (!fresh.empty()) break;
    }
    if (fresh.empty()) break;
    for (int i : fresh) labels[i] = offer_proxy[i];
  }
  return labels;
}

std::vector<int> graphComponents(const NeighborGraph& graph, std::size_t& count) {
  const std::size_t n = graph.size();
  std::vector<int> comp(n, -1);
  std::vector<int> stack;
  count = 0;
  for (std::size_t s = 0; s < n; ++s) {
    if (comp[s] >= 0) continue;
    const int c = static_cast<int>(count++);
    comp[s] = c;
    stack.assign(1, static_cast<int>(s));
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      for (const int* a = graph.begin(i); a != graph.end(i); ++a)
        if (comp[*a] < 0) {
          comp[*a] = c;
          stack.push_back(*a);
        }
    }
  }
  return comp;
}

}  // namespace pss
