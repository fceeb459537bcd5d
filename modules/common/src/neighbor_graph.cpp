// Neighbour graphs (pss/common/neighbor_graph.h): CSR lists, the symmetrised union, and its compact form.
#include <pss/common/detail/util.h>
#include "pss/common/neighbor_graph.h"

#include <omp.h>

#include <algorithm>
#include <vector>

namespace pss {

std::vector<std::vector<int>> NeighborGraph::toLists() const {
  std::vector<std::vector<int>> out(size());
  for (std::size_t i = 0; i < size(); ++i) out[i].assign(begin(i), end(i));
  return out;
}

NeighborGraph NeighborGraph::fromLists(const std::vector<std::vector<int>>& lists) {
  NeighborGraph g;
  g.offsets.resize(lists.size() + 1);
  g.offsets[0] = 0;
  for (std::size_t i = 0; i < lists.size(); ++i) g.offsets[i + 1] = g.offsets[i] + static_cast<int>(lists[i].size());
  g.indices.reserve(g.offsets.back());
  for (const auto& l : lists) g.indices.insert(g.indices.end(), l.begin(), l.end());
  return g;
}

NeighborGraph NeighborGraph::fromRows(const LargeVector<int>& rows, int width, const std::vector<int>& counts) {
  NeighborGraph g;
  const std::size_t n = counts.size();
  g.offsets.resize(n + 1);
  g.offsets[0] = 0;
  for (std::size_t i = 0; i < n; ++i) g.offsets[i + 1] = g.offsets[i] + counts[i];
  g.indices.resize(g.offsets[n]);
  for (std::size_t i = 0; i < n; ++i)
    std::copy(rows.begin() + i * width, rows.begin() + i * width + counts[i], g.indices.begin() + g.offsets[i]);
  return g;
}

NeighborGraph symmetrizeNeighborGraph(const NeighborGraph& knn, int threads) {
  const int n = static_cast<int>(knn.size());
  // Reverse lists in CSR form, filled in increasing i: each comes out sorted ascending. Each
  // N_i is then the merge of two sorted lists (its own kNN, sorted, and its reverse list),
  // with duplicates dropped: linear in the edges, no per-sample sort of the union.
  std::vector<int> roff(n + 1, 0);
  for (int i = 0; i < n; ++i)
    for (const int* it = knn.begin(i); it != knn.end(i); ++it)
      if (*it >= 0 && *it < n) ++roff[*it + 1];
  for (int i = 0; i < n; ++i) roff[i + 1] += roff[i];
  std::vector<int> rev(roff[n]);
  {
    std::vector<int> fill(roff.begin(), roff.end() - 1);
    for (int i = 0; i < n; ++i)
      for (const int* it = knn.begin(i); it != knn.end(i); ++it)
        if (*it >= 0 && *it < n) rev[fill[*it]++] = i;
  }
  std::vector<int> room(n + 1, 0);
  for (int i = 0; i < n; ++i) room[i + 1] = room[i] + static_cast<int>(knn.degree(i)) + (roff[i + 1] - roff[i]);
  std::vector<int> buf(room[n]);
  std::vector<int> len(n);
#pragma omp parallel num_threads(detail::threadCount(threads))
  {
    std::vector<int> own;
#pragma omp for schedule(dynamic, 4096)
    for (int i = 0; i < n; ++i) {
      own.clear();
      for (const int* it = knn.begin(i); it != knn.end(i); ++it)
        if (*it >= 0 && *it < n) own.push_back(*it);
      std::sort(own.begin(), own.end());
      const int* r = rev.data() + roff[i];
      const int* re = rev.data() + roff[i + 1];
      int* out = buf.data() + room[i];
      int* o = out;
      std::size_t a = 0;
      while (a < own.size() || r != re) {
        int v;
        if (r == re || (a < own.size() && own[a] <= *r)) {
          v = own[a++];
          if (r != re && *r == v) ++r;
        } else {
          v = *r++;
        }
        if (o == out || o[-1] != v) *o++ = v;
      }
      len[i] = static_cast<int>(o - out);
    }
  }
  NeighborGraph out;
  out.offsets.resize(n + 1);
  out.offsets[0] = 0;
  for (int i = 0; i < n; ++i) out.offsets[i + 1] = out.offsets[i] + len[i];
  out.indices.resize(out.offsets[n]);
  for (int i = 0; i < n; ++i) std::copy(buf.begin() + room[i], buf.begin() + room[i] + len[i], out.indices.begin() + out.offsets[i]);
  return out;
}

std::vector<std::vector<int>> SymmetricNeighborGraph::toLists() const {
  const std::size_t n = size();
  std::vector<std::vector<int>> out(n);
  for (std::size_t w = 0; w < n; ++w) {
    const std::size_t i = order.empty() ? w : static_cast<std::size_t>(order[w]);
    auto& list = out[i];
    forEach(w, [&](int j) { list.push_back(order.empty() ? j : order[j]); });
    std::sort(list.begin(), list.end());
  }
  return out;
}

// N_i = kNN(i) u { j : i in kNN(j) } without materialising the union (see
// SymmetricNeighborGraph): one flag per kNN entry, and the reverse edges that are not mutual.
SymmetricNeighborGraph symmetricNeighborGraph(NeighborGraph knn, bool symmetrize, bool clean, int threads) {
  SymmetricNeighborGraph g;
  const int n = static_cast<int>(knn.size());
  const int nthreads = detail::threadCount(threads);
  const int* idx = knn.indices.data();
  const int* off = knn.offsets.data();
  g.keep.resize(knn.indices.size());
  // 1 = kept, 2 = kept and i missing from kNN(j) (then i goes to extra(j)). A caller's lists
  // may hold i itself, repeats or bad indices: those are dropped (0); ours hold none.
#pragma omp parallel for schedule(dynamic, 4096) num_threads(nthreads)
  for (int i = 0; i < n; ++i) {
    for (int a = off[i]; a < off[i + 1]; ++a) {
      const int j = idx[a];
      bool ok = true;
      if (!clean) {
        ok = j >= 0 && j < n && j != i;
        for (int b = off[i]; b < a && ok; ++b) ok = idx[b] != j;
      }
      unsigned char flag = ok ? 1 : 0;
      if (ok && symmetrize) {
        int hit = 0;
        for (int b = off[j]; b < off[j + 1]; ++b) hit |= idx[b] == i;  // branch-free scan
        if (!hit) flag = 2;
      }
      g.keep[a] = flag;
    }
  }
  g.extra_offsets.assign(n + 1, 0);
  if (symmetrize) {
    LargeVector<int>& xo = g.extra_offsets;
#pragma omp parallel for schedule(dynamic, 4096) num_threads(nthreads)
    for (int i = 0; i < n; ++i)
      for (int a = off[i]; a < off[i + 1]; ++a)
        if (g.keep[a] == 2) {
#pragma omp atomic
          ++xo[idx[a] + 1];
        }
    for (int i = 0; i < n; ++i) xo[i + 1] += xo[i];
    g.extra.resize(xo[n]);
    LargeVector<int> fill(xo.begin(), xo.end() - 1);
#pragma omp parallel for schedule(dynamic, 4096) num_threads(nthreads)
    for (int i = 0; i < n; ++i)
      for (int a = off[i]; a < off[i + 1]; ++a)
        if (g.keep[a] == 2) {
          int at;
#pragma omp atomic capture
          at = fill[idx[a]]++;
          g.extra[at] = i;
        }
    // The fill order depends on the threads; sorted, each extra(j) is the same for any count.
#pragma omp parallel for schedule(dynamic, 4096) num_threads(nthreads)
    for (int j = 0; j < n; ++j) std::sort(g.extra.begin() + xo[j], g.extra.begin() + xo[j + 1]);
  }
  g.knn = std::move(knn);
  return g;
}

}  // namespace pss
