// Consistent normal orientation (pss/common/normal_orientation.h): Prim's walk over a bucket
// queue within blocks of a spatial order, the blocks' trees joined by Kruskal.
#include <pss/common/detail/util.h>
#include "pss/common/normal_orientation.h"

#include <omp.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <functional>
#include <queue>
#include <type_traits>
#include <vector>

namespace pss {
namespace {

constexpr int kLevels = 1024;

// Edge cost 1 - |n_i . n_j| quantised on the scale of the angle (sqrt of the cost, 1024
// levels, about 0.1 degree apart near zero).
int costLevel(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double q = std::sqrt(std::max(1.0 - std::abs(a.dot(b)), 0.0)) * (kLevels - 1);
  return q < kLevels - 1 ? static_cast<int>(q) : kLevels - 1;
}

// The queues of Prim's walk. A bucket queue over the quantised costs: a push and a pop cost
// O(1) instead of a heap's O(log E); within a level the newest entry goes first, and a sample
// is queued again only at a lower level. A tree within one level of the minimum spanning tree
// orients as well: what matters is to cross sharp bends last.
class LevelQueue {
public:
  struct Item {
    int sample, parent;
    double cost;
  };
  LevelQueue(int s, int n) : s_(s), buckets_(kLevels), key_(n, kLevels) {}
  static double cost(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return costLevel(a, b); }
  void push(double cost, int sample, int parent) {
    const int l = static_cast<int>(cost);
    if (l >= key_[sample - s_]) return;
    key_[sample - s_] = l;
    buckets_[l].push_back({sample, parent, cost});
    ++queued_;
    lowest_ = std::min(lowest_, l);
  }
  bool empty() const { return queued_ == 0; }
  Item pop() {
    while (buckets_[lowest_].empty()) ++lowest_;
    const Item top = buckets_[lowest_].back();
    buckets_[lowest_].pop_back();
    --queued_;
    return top;
  }

private:
  int s_;
  std::vector<std::vector<Item>> buckets_;
  std::vector<int> key_;
  int lowest_ = kLevels;  // no non-empty bucket below this one
  std::size_t queued_ = 0;
};

// Exact costs 1 - |n_i . n_j| over a binary heap, every candidate edge queued; the smallest
// (cost, sample, parent) first, so the tree is unique.
class ExactQueue {
public:
  struct Item {
    int sample, parent;
    double cost;
    bool operator>(const Item& o) const {
      return cost != o.cost ? cost > o.cost : (sample != o.sample ? sample > o.sample : parent > o.parent);
    }
  };
  ExactQueue(int, int) {}
  static double cost(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return 1.0 - std::abs(a.dot(b)); }
  void push(double cost, int sample, int parent) { heap_.push({sample, parent, cost}); }
  bool empty() const { return heap_.empty(); }
  Item pop() {
    const Item top = heap_.top();
    heap_.pop();
    return top;
  }

private:
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap_;
};

// An edge of the forest or between blocks, ordered by (cost, i, j).
struct Edge {
  double cost;
  int i, j;
  bool operator<(const Edge& o) const { return cost != o.cost ? cost < o.cost : (i != o.i ? i < o.i : j < o.j); }
};

// Prim's walk over the samples [s, e) and the edges among them, for any neighbour iteration
// for_each(i, f) (f called with every neighbour j of i). nrm holds the normals and comes back
// oriented along the trees (each tree's highest sample pointing up); flipped[i] is set where
// the sign changed. The tree edges (sample, parent, cost) are appended to \a tree.
template <class Queue, class Normals, class Flags, class Positions, class ForEach>
void primInBlock(Normals& nrm, const Flags& usable, const Positions& positions, const ForEach& for_each, int s, int e,
                 std::vector<char>& flipped, std::vector<Edge>& tree) {
  const int n = e - s;
  std::vector<int> order;
  order.reserve(n);
  for (int i = s; i < e; ++i)
    if (usable[i]) order.push_back(i);
  // Seeds in decreasing z: the first unvisited sample is the highest of its component.
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    if (positions[a].z() != positions[b].z()) return positions[a].z() > positions[b].z();
    return a < b;
  });
  std::vector<char> done(n, 0);
  Queue queue(s, n);
  for (int seed : order) {
    if (done[seed - s]) continue;
    if (nrm[seed].z() < 0.0) {
      nrm[seed] = -nrm[seed];
      flipped[seed] = 1;
    }
    queue.push(0.0, seed, -1);
    while (!queue.empty()) {
      const auto top = queue.pop();
      const int i = top.sample;
      if (done[i - s]) continue;
      done[i - s] = 1;
      if (top.parent >= 0) {
        if (nrm[i].dot(nrm[top.parent]) < 0.0) {
          nrm[i] = -nrm[i];
          flipped[i] ^= 1;
        }
        tree.push_back({top.cost, std::min(i, top.parent), std::max(i, top.parent)});
      }
      const Eigen::Vector3d ni = nrm[i];
      for_each(i, [&](int j) {
        if (j < s || j >= e || done[j - s] || !usable[j]) return;
        queue.push(Queue::cost(ni, nrm[j]), j, i);
      });
    }
  }
}

// Union-find over the samples with the parity of each relative to its parent: after the
// join, parity of i to its root = whether i must be flipped relative to the root.
class ParityUnionFind {
public:
  explicit ParityUnionFind(int n) : parent_(n), size_(n, 1), parity_(n, 0) {
    for (int i = 0; i < n; ++i) parent_[i] = i;
  }
  int find(int i, char& p) {
    p = 0;
    int r = i;
    while (parent_[r] != r) {
      p ^= parity_[r];
      r = parent_[r];
    }
    // Path compression: every node on the way points to the root with its total parity.
    char q = p;
    while (parent_[i] != r) {
      const int next = parent_[i];
      const char step = parity_[i];
      parent_[i] = r;
      parity_[i] = q;
      q ^= step;
      i = next;
    }
    return r;
  }
  // Joins the sets of i and j so that parity(i) ^ parity(j) = differ; false if already one.
  bool unite(int i, int j, char differ) {
    char pi, pj;
    const int ri = find(i, pi), rj = find(j, pj);
    if (ri == rj) return false;
    const int big = size_[ri] >= size_[rj] ? ri : rj, small = big == ri ? rj : ri;
    parent_[small] = big;
    parity_[small] = static_cast<char>(pi ^ pj ^ differ);
    size_[big] += size_[small];
    return true;
  }

private:
  std::vector<int> parent_, size_;
  std::vector<char> parity_;
};

// The sign of every connected component from its seed sample (NormalOrientationOptions::seed):
// root_sign[r] = 1 where the component of root r must be flipped. sign_of(i) is the normal of
// i with its tree's sign applied, root_of(i) its component's root (-1: not usable).
template <class Normals, class Positions, class SignOf, class RootOf>
std::vector<char> seedSigns(const Normals& nrm, const Positions& positions, const SignOf& sign_of, const RootOf& root_of,
                            int total, const NormalOrientationOptions& o) {
  const int n = static_cast<int>(nrm.size());
  const bool far_seed = o.seed == OrientationSeed::FarthestFromCentroid;
  std::vector<int> top(total, -1), pick(o.seed == OrientationSeed::MaxZ ? 0 : total, -1);
  std::vector<Eigen::Vector3d> centroid(far_seed ? total : 0, Eigen::Vector3d::Zero());
  std::vector<int> members(far_seed ? total : 0, 0);
  for (int i = 0; i < n; ++i) {
    const int r = root_of(i);
    if (r < 0) continue;
    int& h = top[r];
    if (h < 0 || positions[i].z() > positions[h].z()) h = i;  // ties: the lowest index
    if (far_seed) {
      centroid[r] += positions[i];
      ++members[r];
    }
  }
  for (int r = 0; r < static_cast<int>(members.size()); ++r)
    if (members[r] > 0) centroid[r] /= static_cast<double>(members[r]);
  if (o.seed != OrientationSeed::MaxZ)
    for (int i = 0; i < n; ++i) {
      const int r = root_of(i);
      if (r < 0) continue;
      int& b = pick[r];
      const Eigen::Vector3d& c = o.seed == OrientationSeed::Viewpoint ? o.viewpoint : centroid[r];
      const double d = (positions[i] - c).squaredNorm();
      if (b < 0 || (o.seed == OrientationSeed::Viewpoint ? d < (positions[b] - c).squaredNorm()
                                                         : d > (positions[b] - c).squaredNorm()))
        b = i;
    }
  std::vector<char> root_sign(total, 0);
  for (int r = 0; r < total; ++r) {
    if (top[r] < 0) continue;
    bool use_max_z = o.seed == OrientationSeed::MaxZ;
    if (o.seed == OrientationSeed::Viewpoint) {
      root_sign[r] = sign_of(pick[r]).dot(o.viewpoint - positions[pick[r]]) < 0.0;
    } else if (!use_max_z) {
      const Eigen::Vector3d d = positions[pick[r]] - centroid[r];
      const double cosine = d.norm() > 0.0 ? sign_of(pick[r]).dot(d) / d.norm() : 0.0;
      // A tangent normal at the farthest point: an open, flat-ish patch; there "outward" means nothing.
      use_max_z = std::abs(cosine) < 0.1;
      root_sign[r] = cosine < 0.0;
    }
    if (use_max_z) root_sign[r] = sign_of(top[r]).z() < 0.0;
  }
  return root_sign;
}

// The same orientation in parallel, for samples in a spatial (Morton) order: Prim within
// fixed blocks of the order (independent of the thread count), then Kruskal over the edges
// between the blocks, cheapest first, signs by union-find with parity. With quantised costs
// the blocks' trees are kept as they are (their edges go first); with exact costs they take
// part in the Kruskal order too, so the forest is the minimum spanning forest of the whole
// graph (a minimum spanning tree's edges within a block are in the block's own tree).
// Finally, per connected component, the seed is pointed as NormalOrientationOptions::seed says
// (MaxZ: the highest sample gets n_z >= 0, as in a serial walk).
template <class Queue, class Normals, class Flags, class Positions, class ForEach>
NormalOrientationResult propagateOrientationInBlocks(Normals& nrm, const Flags& usable, const Positions& positions,
                                                     const ForEach& for_each, const NormalOrientationOptions& o) {
  const int n = static_cast<int>(nrm.size());
  const int nthreads = detail::threadCount(o.threads);
  constexpr int kBlock = 16384;
  const int blocks = (n + kBlock - 1) / kBlock;
  std::vector<char> flipped(n, 0);
  std::vector<std::vector<Edge>> tree(blocks), cross(blocks);
#pragma omp parallel for schedule(dynamic, 1) num_threads(nthreads)
  for (int b = 0; b < blocks; ++b) {
    const int s = b * kBlock, e = std::min(n, s + kBlock);
    primInBlock<Queue>(nrm, usable, positions, for_each, s, e, flipped, tree[b]);
    for (int i = s; i < e; ++i) {
      if (!usable[i]) continue;
      // Edges leaving the block, lower end first (an edge seen from both ends is harmless).
      for_each(i, [&](int j) {
        if ((j < s || j >= e) && usable[j]) cross[b].push_back({Queue::cost(nrm[i], nrm[j]), std::min(i, j), std::max(i, j)});
      });
    }
  }
  const bool exact = std::is_same<Queue, ExactQueue>::value;
  ParityUnionFind sets(n);
  std::vector<Edge> edges;
  for (const auto& t : tree) {
    if (exact)
      edges.insert(edges.end(), t.begin(), t.end());
    else
      for (const Edge& ed : t) sets.unite(ed.i, ed.j, 0);  // oriented alike by the walk
  }
  for (const auto& c : cross) edges.insert(edges.end(), c.begin(), c.end());
  std::sort(edges.begin(), edges.end());
  // The signs so far (after the walks) must agree across each edge of the forest.
  for (const Edge& ed : edges) sets.unite(ed.i, ed.j, nrm[ed.i].dot(nrm[ed.j]) < 0.0);
  std::vector<int> root(n, -1);
  std::vector<char> sign(n, 0);
  NormalOrientationResult result;
  for (int i = 0; i < n; ++i)
    if (usable[i]) {
      root[i] = sets.find(i, sign[i]);
      result.components += root[i] == i;
    }
  const std::vector<char> root_sign = seedSigns(
      nrm, positions, [&](int i) -> Eigen::Vector3d { return sign[i] ? -nrm[i] : nrm[i]; },
      [&](int i) { return root[i]; }, n, o);
#pragma omp parallel for schedule(static) num_threads(nthreads)
  for (int i = 0; i < n; ++i)
    if (usable[i]) {
      const char f = static_cast<char>(sign[i] ^ root_sign[root[i]]);
      if (f) nrm[i] = -nrm[i];
      flipped[i] ^= f;
    }
  result.flipped = std::move(flipped);
  return result;
}

template <class Normals, class Flags, class Positions, class ForEach>
NormalOrientationResult propagate(Normals& nrm, const Flags& usable, const Positions& positions, const ForEach& for_each,
                                  const NormalOrientationOptions& o) {
  if (o.exact_costs) return propagateOrientationInBlocks<ExactQueue>(nrm, usable, positions, for_each, o);
  return propagateOrientationInBlocks<LevelQueue>(nrm, usable, positions, for_each, o);
}

}  // namespace

NormalOrientationResult propagateNormalOrientation(LargeVector<Eigen::Vector3d>& normals, const LargeVector<char>& usable,
                                                   const LargeVector<Eigen::Vector3d>& positions,
                                                   const SymmetricNeighborGraph& graph,
                                                   const NormalOrientationOptions& options) {
  return propagate(
      normals, usable, positions, [&](int i, const auto& f) { graph.forEach(i, f); }, options);
}

NormalOrientationResult propagateNormalOrientation(LargeVector<Eigen::Vector3d>& normals, const LargeVector<char>& usable,
                                                   const LargeVector<Eigen::Vector3d>& positions, const NeighborGraph& graph,
                                                   const NormalOrientationOptions& options) {
  const int n = static_cast<int>(graph.size());
  return propagate(
      normals, usable, positions,
      [&](int i, const auto& f) {
        for (const int* it = graph.begin(i); it != graph.end(i); ++it)
          if (*it >= 0 && *it < n) f(*it);
      },
      options);
}

}  // namespace pss
