// VSA flooding over the symmetrised kNN graph and the graph's connected components
// (seed 8.3.2, math.md section 8).
#include "reduction_internal.h"

#include <pss/common/exceptions.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>

namespace pss {
namespace {

/** A queued (E(i, j), j, i): key = the bits of the non-negative float cost above the proxy, so
 *  that integer order is the order of (cost, proxy); ties by point. A total order: the
 *  flooding is deterministic. */
struct QueueItem {
  std::uint64_t key;
  int point;
  bool operator<(const QueueItem& o) const { return key < o.key || (key == o.key && point < o.point); }
};

/** A 4-ary min-heap (half the depth of a binary heap; children of a node share a cache line). */
class MinQueue {
public:
  explicit MinQueue(std::size_t reserve) { items_.reserve(reserve); }
  bool empty() const { return items_.empty(); }
  void push(const QueueItem& q) {
    std::size_t i = items_.size();
    items_.push_back(q);
    while (i > 0) {
      const std::size_t parent = (i - 1) / 4;
      if (!(q < items_[parent])) break;
      items_[i] = items_[parent];
      i = parent;
    }
    items_[i] = q;
  }
  QueueItem pop() {
    const QueueItem top = items_[0];
    const QueueItem last = items_.back();
    items_.pop_back();
    const std::size_t n = items_.size();
    if (n == 0) return top;
    std::size_t i = 0;
    for (;;) {
      const std::size_t c = 4 * i + 1;
      if (c >= n) break;
      std::size_t best = c;
      const std::size_t e = std::min(c + 4, n);
      for (std::size_t d = c + 1; d < e; ++d)
        if (items_[d] < items_[best]) best = d;
      if (!(items_[best] < last)) break;
      items_[i] = items_[best];
      i = best;
    }
    items_[i] = last;
    return top;
  }

private:
  std::vector<QueueItem> items_;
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
  MinQueue queue(n + n / 2);
  auto push = [&](int i, int j) {
    if (labels[i] >= 0 || queued[i] == j) return;
    queued[i] = j;
    const float c = static_cast<float>(
        assignmentCost(points.positions[i], points.normals[i], 1.0, proxies[j], lambda));
    std::uint32_t bits;
    std::memcpy(&bits, &c, sizeof(bits));  // c >= 0: the bits order like the values
    queue.push({(static_cast<std::uint64_t>(bits) << 32) | static_cast<std::uint32_t>(j), i});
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
    const QueueItem q = queue.pop();
    if (labels[q.point] >= 0) continue;
    const int j = static_cast<int>(q.key & 0xFFFFFFFFu);
    labels[q.point] = j;
    grow(q.point, j);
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
