// VSA flooding over the symmetrised kNN graph and the graph's connected components
// (seed 8.3.2, math.md section 8).
#include "reduction_internal.h"

#include <pss/common/exceptions.h>

#include <algorithm>
#include <queue>
#include <string>

namespace pss {
namespace {

struct QueueItem {
  float cost;
  int proxy;
  int point;
};

// Min-queue order: cost, then proxy, then point (a total order: the flooding is deterministic).
struct Later {
  bool operator()(const QueueItem& a, const QueueItem& b) const {
    if (a.cost != b.cost) return a.cost > b.cost;
    if (a.proxy != b.proxy) return a.proxy > b.proxy;
    return a.point > b.point;
  }
};

}  // namespace

std::vector<int> floodRegions(const ReductionPoints& points, const std::vector<ProxyShape>& proxies,
                              const std::vector<int>& seeds, double lambda) {
  const std::size_t n = points.size();
  if (seeds.size() != proxies.size())
    throw InvalidInputError("floodRegions: " + std::to_string(seeds.size()) + " seeds for " +
                            std::to_string(proxies.size()) + " proxies");
  std::vector<int> labels(n, -1);
  // The last proxy that queued a point: the cost of (i, j) does not depend on the neighbour
  // it came through, so one entry per (i, j) in a row is enough.
  std::vector<int> queued(n, -1);
  std::vector<QueueItem> storage;
  storage.reserve(n + n / 2);
  std::priority_queue<QueueItem, std::vector<QueueItem>, Later> queue(Later(), std::move(storage));
  auto push = [&](int i, int j) {
    if (labels[i] >= 0 || queued[i] == j) return;
    queued[i] = j;
    const float c = static_cast<float>(
        assignmentCost(points.positions[i], points.normals[i], points.areas[i], proxies[j], lambda));
    queue.push({c, j, i});
  };
  auto grow = [&](int i, int j) {
    for (const int* a = points.graph.begin(i); a != points.graph.end(i); ++a) push(*a, j);
  };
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
  for (std::size_t j = 0; j < seeds.size(); ++j) grow(seeds[j], static_cast<int>(j));
  while (!queue.empty()) {
    const QueueItem q = queue.top();
    queue.pop();
    if (labels[q.point] >= 0) continue;
    labels[q.point] = q.proxy;
    grow(q.point, q.proxy);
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
