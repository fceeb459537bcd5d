#pragma once
// Internal: consistent orientation of the estimated normals by propagation over a neighbour
// graph (Prim's walk, and its parallel form over blocks of a spatial order).
#include <pss/common/detail/util.h>
#include "pss/ellipsoids/covariance_ellipsoid.h"

#include <omp.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <vector>

namespace pss {
namespace orientation {

inline void flip(Ellipsoid& e) {
  e.normal = -e.normal;
  e.t2 = -e.t2;  // keeps t1 x t2 = n
}



inline constexpr int kLevels = 1024;

// Edge cost 1 - |n_i . n_j| quantised on the scale of the angle (sqrt of the cost, 1024
// levels, about 0.1 degree apart near zero).
inline int costLevel(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double q = std::sqrt(std::max(1.0 - std::abs(a.dot(b)), 0.0)) * (kLevels - 1);
  return q < kLevels - 1 ? static_cast<int>(q) : kLevels - 1;
}

// Prim's walk of propagateEllipsoidOrientation over the samples [s, e) and the edges among
// them, for any neighbour iteration for_each(i, f) (f called with every neighbour j of i).
// nrm holds the normals (zero where unusable) and comes back oriented; flipped[i] is set
// where the sign changed and comp[i] to the index (from 0) of the tree that reached i.
// Returns the number of trees.
template <class Normals, class Flags, class Positions, class ForEach>
int propagateOrientation(Normals& nrm, const Flags& usable, const Positions& positions, const ForEach& for_each, int s,
                         int e, std::vector<char>& flipped, std::vector<int>& comp) {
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
  // Prim with a bucket queue over the quantised costs: a push and a pop cost O(1) instead of
  // a heap's O(log E). Within a level the newest entry goes first; the walk is serial, so
  // the result is deterministic. A tree within one level of the minimum spanning tree
  // orients as well: what matters is to cross sharp bends last.
  struct Item {
    int sample, parent;
  };
  std::vector<std::vector<Item>> buckets(kLevels);
  std::vector<int> key(n, kLevels);
  int lowest = kLevels;  // no non-empty bucket below this one
  std::size_t queued = 0;
  int trees = 0;
  for (int seed : order) {
    if (done[seed - s]) continue;
    if (nrm[seed].z() < 0.0) {
      nrm[seed] = -nrm[seed];
      flipped[seed] = 1;
    }
    key[seed - s] = 0;
    buckets[0].push_back({seed, -1});
    lowest = 0;
    queued = 1;
    while (queued > 0) {
      while (buckets[lowest].empty()) ++lowest;
      const Item top = buckets[lowest].back();
      buckets[lowest].pop_back();
      --queued;
      const int i = top.sample;
      if (done[i - s]) continue;
      done[i - s] = 1;
      comp[i] = trees;
      if (top.parent >= 0 && nrm[i].dot(nrm[top.parent]) < 0.0) {
        nrm[i] = -nrm[i];
        flipped[i] ^= 1;
      }
      const Eigen::Vector3d ni = nrm[i];
      for_each(i, [&](int j) {
        if (j < s || j >= e || done[j - s] || !usable[j]) return;
        const int l = costLevel(ni, nrm[j]);
        if (l < key[j - s]) {
          key[j - s] = l;
          buckets[l].push_back({j, i});
          ++queued;
          lowest = std::min(lowest, l);
        }
      });
    }
    ++trees;
  }
  return trees;
}

// The same orientation in parallel, for samples in a spatial (Morton) order: Prim within
// fixed blocks of the order (independent of the thread count), then the blocks' trees joined
// by Kruskal over the edges between them, cheapest first, each tree's sign fixed relative to
// the tree it joins (union-find with parity); finally, per connected component, the highest
// sample gets n_z >= 0 as in the serial walk. The result is a spanning forest whose parts are
// minimum spanning trees, joined by the cheapest crossings: a sharp bend is still crossed
// last within a block, and between blocks only where no cheaper crossing joins them.
template <class Normals, class Flags, class Positions, class ForEach>
std::vector<char> propagateOrientationInBlocks(Normals& nrm, const Flags& usable, const Positions& positions,
                                               const ForEach& for_each, int threads) {
  const int n = static_cast<int>(nrm.size());
  constexpr int kBlock = 16384;
  const int blocks = (n + kBlock - 1) / kBlock;
  std::vector<char> flipped(n, 0);
  std::vector<int> comp(n, -1), trees(blocks, 0);
  struct Edge {
    int level, i, j;
    bool operator<(const Edge& o) const {
      return level != o.level ? level < o.level : (i != o.i ? i < o.i : j < o.j);
    }
  };
  std::vector<std::vector<Edge>> cross(blocks);
#pragma omp parallel for schedule(dynamic, 1) num_threads(detail::threadCount(threads))
  for (int b = 0; b < blocks; ++b) {
    const int s = b * kBlock, e = std::min(n, s + kBlock);
    trees[b] = propagateOrientation(nrm, usable, positions, for_each, s, e, flipped, comp);
  }
  std::vector<int> base(blocks + 1, 0);
  for (int b = 0; b < blocks; ++b) base[b + 1] = base[b] + trees[b];
#pragma omp parallel for schedule(dynamic, 1) num_threads(detail::threadCount(threads))
  for (int b = 0; b < blocks; ++b) {
    const int s = b * kBlock, e = std::min(n, s + kBlock);
    for (int i = s; i < e; ++i) {
      if (!usable[i]) continue;
      comp[i] += base[b];
      // Edges leaving the block, lower end first (an edge seen from both ends is harmless).
      for_each(i, [&](int j) {
        if ((j < s || j >= e) && usable[j])
          cross[b].push_back({costLevel(nrm[i], nrm[j]), std::min(i, j), std::max(i, j)});
      });
    }
  }
  std::vector<Edge> edges;
  for (const auto& c : cross) edges.insert(edges.end(), c.begin(), c.end());
  std::sort(edges.begin(), edges.end());
  // Union-find over the trees; parity[t] = sign of t relative to its parent.
  const int total = base[blocks];
  std::vector<int> parent(total), size(total, 1);
  std::vector<char> parity(total, 0);
  for (int t = 0; t < total; ++t) parent[t] = t;
  auto find = [&](int t, char& p) {
    p = 0;
    while (parent[t] != t) {
      p ^= parity[t];
      t = parent[t];
    }
    return t;
  };
  for (const Edge& ed : edges) {
    char pa, pb;
    const int ra = find(comp[ed.i], pa), rb = find(comp[ed.j], pb);
    if (ra == rb) continue;
    // Signs s_a ^ s_b must equal "the normals disagree" for this edge.
    const char disagree = nrm[ed.i].dot(nrm[ed.j]) < 0.0;
    const int big = size[ra] >= size[rb] ? ra : rb, small = big == ra ? rb : ra;
    parent[small] = big;
    parity[small] = static_cast<char>(pa ^ pb ^ disagree);
    size[big] += size[small];
  }
  // Each tree's sign relative to its root, then the highest sample of each root's component.
  std::vector<char> tree_sign(total);
  std::vector<int> root(total);
  for (int t = 0; t < total; ++t) {
    char p;
    root[t] = find(t, p);
    tree_sign[t] = p;
  }
  std::vector<int> top(total, -1);
  for (int i = 0; i < n; ++i) {
    if (!usable[i]) continue;
    int& h = top[root[comp[i]]];
    if (h < 0 || positions[i].z() > positions[h].z()) h = i;  // ties: the lowest index
  }
  std::vector<char> root_sign(total, 0);
  for (int r = 0; r < total; ++r)
    if (top[r] >= 0) {
      const int h = top[r];
      const double z = tree_sign[comp[h]] ? -nrm[h].z() : nrm[h].z();
      root_sign[r] = z < 0.0;
    }
#pragma omp parallel for schedule(static) num_threads(detail::threadCount(threads))
  for (int i = 0; i < n; ++i)
    if (usable[i]) {
      const int t = comp[i];
      const char f = static_cast<char>(tree_sign[t] ^ root_sign[root[t]]);
      if (f) nrm[i] = -nrm[i];
      flipped[i] ^= f;
    }
  return flipped;
}


}  // namespace orientation
}  // namespace pss
