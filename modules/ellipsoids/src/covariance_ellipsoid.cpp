#include "pss/ellipsoids/covariance_ellipsoid.h"

#include "pss/common/eigen3.h"
#include "pss/common/exceptions.h"
#include "pss/common/neighborhood.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <pss/common/morton.h>

#include "knn_graph.h"

#include <omp.h>

#include <algorithm>
#include <limits>
#include <cmath>
#include <numeric>
#include <queue>
#include <string>
#include <tuple>

namespace pss {

double covarianceGamma(int k) {
  const double s = std::sqrt(static_cast<double>(std::max(k, 1)));
  return (2.0 + s) / (3.0 * s);
}

namespace {

// Largest |eigenvalue| of the symmetric 2x2 [a b; b c].
double maxAbsEigen2(double a, double b, double c) {
  const double m = 0.5 * (a + c), d = std::sqrt(0.25 * (a - c) * (a - c) + b * b);
  return std::max(std::abs(m + d), std::abs(m - d));
}

// Osculating quadric h = (A u^2 + 2 B uv + C v^2) / 2 over the frame (t1, t2, n) at p, by
// least squares; returns false when the neighbours do not determine it (e.g. one row).
bool fitQuadric(const Eigen::Vector3d& p, const Eigen::Ref<const Eigen::Matrix3Xd>& nb, const Eigen::Vector3d& t1,
                const Eigen::Vector3d& t2, const Eigen::Vector3d& n, double& A, double& B, double& C) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
  for (Eigen::Index j = 0; j < nb.cols(); ++j) {
    const Eigen::Vector3d d = nb.col(j) - p;
    const double u = t1.dot(d), v = t2.dot(d), h = n.dot(d);
    const Eigen::Vector3d b(0.5 * u * u, u * v, 0.5 * v * v);
    m.noalias() += b * b.transpose();
    r.noalias() += b * h;
  }
  const double tr = m.trace();
  if (!(tr > 0.0)) return false;
  // Pivoted LDLT: a pivot below 1e-9 of the trace means the quadric is not determined.
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(m);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-9 * tr)) return false;
  const Eigen::Vector3d q = ldlt.solve(r);
  A = q(0);
  B = q(1);
  C = q(2);
  return q.allFinite();
}

int threadCount(int threads) { return threads > 0 ? threads : omp_get_max_threads(); }

}  // namespace

namespace {
EllipsoidEstimate estimateFrom(const Eigen::Vector3d& p, const Eigen::Ref<const Eigen::Matrix3Xd>& nb,
                               const CovarianceEllipsoidOptions& o);
}  // namespace

EllipsoidEstimate estimateCovarianceEllipsoid(const Eigen::Vector3d& p, const Eigen::Ref<const Eigen::Matrix3Xd>& nb,
                                              const CovarianceEllipsoidOptions& o) {
  const int k = static_cast<int>(nb.cols());
  if (o.sectors <= 0 || k < 3) return estimateFrom(p, nb, o);
  // Sector neighbourhood (CovarianceEllipsoidOptions::sectors): in the tangent plane of the
  // whole neighbourhood, the sector_count nearest in each of `sectors` equal angular sectors,
  // the first centred on t1 (grid rows then fall in sector centres, not on their edges).
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  for (int j = 0; j < k; ++j) {
    const Eigen::Vector3d d = nb.col(j) - p;
    sigma.noalias() += d * d.transpose();
  }
  const SymmetricEigen3 eig = eigenSymmetric3(sigma);
  if (!(eig.values(1) > 1e-6 * eig.values(2))) return estimateFrom(p, nb, o);
  const Eigen::Vector3d u = eig.vectors.col(2).normalized(), v = eig.vectors.col(0).cross(u).normalized();
  const int S = o.sectors, per = std::max(1, o.sector_count);
  thread_local std::vector<std::pair<double, int>> best;
  best.assign(static_cast<std::size_t>(S) * per, {std::numeric_limits<double>::infinity(), -1});
  for (int j = 0; j < k; ++j) {
    const Eigen::Vector3d d = nb.col(j) - p;
    const double a = std::atan2(v.dot(d), u.dot(d));
    int sec = static_cast<int>(std::floor(a / (2 * M_PI) * S + 0.5));
    sec = ((sec % S) + S) % S;
    std::pair<double, int> c{d.squaredNorm(), j};
    auto* b = best.data() + static_cast<std::size_t>(sec) * per;
    for (int q = 0; q < per; ++q)
      if (c < b[q]) std::swap(c, b[q]);
  }
  thread_local Eigen::Matrix3Xd sel;
  sel.resize(3, S * per);
  int m = 0;
  for (const auto& b : best)
    if (b.second >= 0) sel.col(m++) = nb.col(b.second);
  if (m < 3) return estimateFrom(p, nb, o);
  return estimateFrom(p, sel.leftCols(m), o);
}

namespace {
EllipsoidEstimate estimateFrom(const Eigen::Vector3d& p, const Eigen::Ref<const Eigen::Matrix3Xd>& nb,
                               const CovarianceEllipsoidOptions& o) {
  EllipsoidEstimate est;
  est.ellipsoid.center = p;
  const int k = static_cast<int>(nb.cols());
  est.neighbors = k;
  if (k < 3) return est;
  // Sigma_i about p_i (eq. 8.11).
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  for (int j = 0; j < k; ++j) {
    const Eigen::Vector3d d = nb.col(j) - p;
    sigma.noalias() += d * d.transpose();
  }
  sigma /= static_cast<double>(k);
  const SymmetricEigen3 eig = eigenSymmetric3(sigma);
  const double l1 = eig.values(2), l2 = eig.values(1), l3 = std::max(eig.values(0), 0.0);
  // Collinear or identical neighbours: no second tangential axis.
  // (1e-6: the closed-form roots of a doubly repeated zero eigenvalue are only sqrt(eps) accurate.)
  if (!(l1 > 0.0) || !(l2 > 1e-6 * l1) || !std::isfinite(l1)) return est;

  Ellipsoid& e = est.ellipsoid;
  e.t1 = eig.vectors.col(2).normalized();
  e.normal = eig.vectors.col(0).normalized();
  e.t2 = e.normal.cross(e.t1).normalized();  // right-handed [t1 t2 n]
  const double g = covarianceGamma(k), s = o.scale;
  // eq. 8.14: a_j = s sqrt(lambda_j / gamma_k).
  e.a1 = s * std::sqrt(l1 / g);
  e.a2 = s * std::sqrt(l2 / g);
  double a3 = s * std::sqrt(l3 / g);

  double A = 0, B = 0, C = 0;
  if (fitQuadric(p, nb, e.t1, e.t2, e.normal, A, B, C)) {
    est.k_max = maxAbsEigen2(A, B, C);
    est.sagitta = 0.5 * maxAbsEigen2(A * e.a1 * e.a1, B * e.a1 * e.a2, C * e.a2 * e.a2);
  } else {
    // Not enough spread for a quadric: the largest normal offset of a neighbour.
    for (int j = 0; j < k; ++j) est.sagitta = std::max(est.sagitta, std::abs(e.normal.dot(nb.col(j) - p)));
  }
  a3 = std::max({a3, o.normal_axis_ratio * e.a2, o.sagitta_factor * est.sagitta});
  e.a3 = a3;

  if (o.min_coverage > 0.0) {
    // Normalised distances r_j = ||H^{-1}(p_j - p)||; the q-th smallest must end below 1.
    const Eigen::Matrix3d m = e.inverseTransform();
    thread_local std::vector<double> r;  // no allocation per sample
    r.resize(k);
    for (int j = 0; j < k; ++j) r[j] = (m * (nb.col(j) - p)).norm();
    const int q = std::min(k, static_cast<int>(std::ceil(o.min_coverage * k - 1e-9)));
    if (q >= 1) {
      std::nth_element(r.begin(), r.begin() + (q - 1), r.end());
      const double need = r[q - 1] * (1.0 + 1e-6);
      if (need >= 1.0 && std::isfinite(need)) {
        est.coverage_scale = need;
        e.a1 *= need;
        e.a2 *= need;
        e.a3 *= need;
      }
    }
  }

  if (e.a2 >= o.sphere_ratio * e.a1) {
    e.a2 = e.a1;
    e.a3 = e.a1;
    est.status = EllipsoidStatus::Sphere;
  } else {
    est.status = EllipsoidStatus::Ok;
  }
  return est;
}
}  // namespace

namespace {
void flip(Ellipsoid& e) {
  e.normal = -e.normal;
  e.t2 = -e.t2;  // keeps t1 x t2 = n
}
}  // namespace

void orientEllipsoidNormals(std::vector<EllipsoidEstimate>& estimates, const std::vector<Eigen::Vector3d>& reference) {
  const std::size_t n = std::min(estimates.size(), reference.size());
  for (std::size_t i = 0; i < n; ++i)
    if (estimates[i].status != EllipsoidStatus::Degenerate && estimates[i].ellipsoid.normal.dot(reference[i]) < 0.0)
      flip(estimates[i].ellipsoid);
}

namespace {

constexpr int kLevels = 1024;

// Edge cost 1 - |n_i . n_j| quantised on the scale of the angle (sqrt of the cost, 1024
// levels, about 0.1 degree apart near zero).
int costLevel(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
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
#pragma omp parallel for schedule(dynamic, 1) num_threads(threadCount(threads))
  for (int b = 0; b < blocks; ++b) {
    const int s = b * kBlock, e = std::min(n, s + kBlock);
    trees[b] = propagateOrientation(nrm, usable, positions, for_each, s, e, flipped, comp);
  }
  std::vector<int> base(blocks + 1, 0);
  for (int b = 0; b < blocks; ++b) base[b + 1] = base[b] + trees[b];
#pragma omp parallel for schedule(dynamic, 1) num_threads(threadCount(threads))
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
#pragma omp parallel for schedule(static) num_threads(threadCount(threads))
  for (int i = 0; i < n; ++i)
    if (usable[i]) {
      const int t = comp[i];
      const char f = static_cast<char>(tree_sign[t] ^ root_sign[root[t]]);
      if (f) nrm[i] = -nrm[i];
      flipped[i] ^= f;
    }
  return flipped;
}

}  // namespace

void propagateEllipsoidOrientation(std::vector<EllipsoidEstimate>& est, const std::vector<Eigen::Vector3d>& positions,
                                   const NeighborGraph& graph) {
  const int n = static_cast<int>(est.size());
  // The walk touches a normal per edge: keep them in one compact array (24 bytes a sample
  // instead of a whole estimate), NaN-free, with the sign applied so far.
  std::vector<Eigen::Vector3d> nrm(n);
  std::vector<char> usable(n);
  for (int i = 0; i < n; ++i) {
    usable[i] = est[i].status != EllipsoidStatus::Degenerate;
    nrm[i] = usable[i] ? est[i].ellipsoid.normal : Eigen::Vector3d::Zero();
  }
  std::vector<char> flipped(n, 0);
  std::vector<int> comp(n, -1);
  propagateOrientation(
      nrm, usable, positions,
      [&](int i, const auto& f) {
        for (const int* it = graph.begin(i); it != graph.end(i); ++it)
          if (*it >= 0 && *it < n) f(*it);
      },
      0, n, flipped, comp);
  for (int i = 0; i < n; ++i)
    if (flipped[i]) flip(est[i].ellipsoid);
}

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
#pragma omp parallel num_threads(threadCount(threads))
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

namespace {

// N_i = kNN(i) u { j : i in kNN(j) } without materialising the union (see
// SymmetricNeighborGraph): one flag per kNN entry, and the reverse edges that are not mutual.
SymmetricNeighborGraph symmetricGraph(NeighborGraph knn, bool symmetrize, bool clean, int threads) {
  SymmetricNeighborGraph g;
  const int n = static_cast<int>(knn.size());
  const int nthreads = threadCount(threads);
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

void validate(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals, int k,
              const CovarianceEllipsoidOptions& o, const std::vector<std::vector<int>>* knn) {
  const std::string fn = "estimateCovarianceEllipsoids: ";
  const int n = static_cast<int>(positions.size());
  if (n == 0) throw InvalidInputError(fn + "the point set is empty");
  if (k < 3) throw InvalidInputError(fn + "k = " + std::to_string(k) + " must be at least 3");
  if (k >= n)
    throw InvalidInputError(fn + "k = " + std::to_string(k) + " needs more than k points, got " + std::to_string(n));
  for (int i = 0; i < n; ++i)
    if (!positions[i].allFinite())
      throw InvalidInputError(fn + "point " + std::to_string(i) + " has a non-finite coordinate");
  if (!normals.empty() && normals.size() != positions.size())
    throw InvalidInputError(fn + std::to_string(normals.size()) + " normals for " + std::to_string(n) + " points");
  if (knn && knn->size() != positions.size())
    throw InvalidInputError(fn + std::to_string(knn->size()) + " neighbour lists for " + std::to_string(n) + " points");
  if (!(o.scale > 0.0) || !std::isfinite(o.scale))
    throw InvalidInputError(fn + "scale = " + std::to_string(o.scale) + " must be positive");
  if (!(o.min_coverage >= 0.0) || !(o.min_coverage <= 1.0))
    throw InvalidInputError(fn + "min_coverage = " + std::to_string(o.min_coverage) + " must be in [0, 1]");
  if (!(o.normal_axis_ratio >= 0.0) || !(o.sagitta_factor >= 0.0) || !(o.sphere_ratio >= 0.0))
    throw InvalidInputError(fn + "normal_axis_ratio, sagitta_factor and sphere_ratio must be >= 0");
  if (o.sectors < 0 || o.sectors == 1 || o.sectors == 2)
    throw InvalidInputError(fn + "sectors = " + std::to_string(o.sectors) + " must be 0 (off) or at least 3");
  if (o.sectors > 0 && o.sector_count < 1)
    throw InvalidInputError(fn + "sector_count = " + std::to_string(o.sector_count) + " must be at least 1");
}

class VectorSink : public detail::EllipsoidSink {
public:
  explicit VectorSink(std::size_t n) : out(n) {}
  void put(int i, const EllipsoidEstimate& e) override { out[i] = e; }
  void flip(int i) override { pss::flip(out[i].ellipsoid); }
  std::vector<EllipsoidEstimate> out;
};

}  // namespace

namespace detail {

void estimateCovarianceEllipsoids(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals,
                                  int k, const CovarianceEllipsoidOptions& o, const std::vector<std::vector<int>>* knn,
                                  EllipsoidSink& sink, SymmetricNeighborGraph* graph_out) {
  validate(positions, normals, k, o, knn);
  const int n = static_cast<int>(positions.size());
  // Our own graph is built in Morton order: neighbours are then near in memory, so the kNN
  // queries, the symmetrisation, the covariance gathers and the orientation walk stay in cache
  // instead of missing on every edge of a scan stored in acquisition (or random) order. Ties
  // of the kNN are broken by the spatial index instead of the input index; nothing else
  // depends on the order. A caller's graph is used in the caller's order.
  LargeVector<int> order;  // working index -> caller index (empty: identity)
  LargeVector<Eigen::Vector3d> sorted_positions;
  // Fine cells of 2^-20 of the extent: the kNN grid uses Morton blocks of them as its cells.
  Eigen::Vector3d lo = positions[0];
  double cell = 1.0;
  if (!knn) {
    Eigen::Vector3d hi = positions[0];
    for (const auto& p : positions) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    cell = std::max((hi - lo).maxCoeff(), 1e-300) / 1048576.0;
    LargeVector<std::pair<std::uint64_t, int>> keyed(n);
    for (int i = 0; i < n; ++i) keyed[i] = {mortonKey(positions[i], lo, cell), i};
    std::sort(keyed.begin(), keyed.end());
    order.resize(n);
    sorted_positions.resize(n);
    for (int q = 0; q < n; ++q) {
      order[q] = keyed[q].second;
      sorted_positions[q] = positions[order[q]];
    }
  }
  if (knn) sorted_positions.assign(positions.begin(), positions.end());
  const LargeVector<Eigen::Vector3d>& pos = sorted_positions;
  auto caller = [&](int w) { return order.empty() ? w : order[w]; };

  SymmetricNeighborGraph graph =
      symmetricGraph(knn ? NeighborGraph::fromLists(*knn) : kNearestNeighborGraphOnGrid(pos, k, o.threads, lo, cell),
                     o.symmetrize, /*clean=*/knn == nullptr, o.threads);

  // Estimates straight to the sink; the normals stay here, compactly, for the orientation walk.
  const bool orient_by_reference = !normals.empty();
  const bool propagate = !orient_by_reference && o.orient;
  LargeVector<Eigen::Vector3d> nrm(propagate ? n : 0);
  LargeVector<char> usable(propagate ? n : 0);
#pragma omp parallel num_threads(threadCount(o.threads))
  {
    Eigen::Matrix3Xd buf(3, 64);
#pragma omp for schedule(dynamic, 512)
    for (int w = 0; w < n; ++w) {
      Eigen::Index deg = 0;
      graph.forEach(w, [&](int j) {
        if (deg == buf.cols()) buf.conservativeResize(3, 2 * buf.cols());  // grows rarely
        buf.col(deg++) = pos[j];
      });
      EllipsoidEstimate e = estimateCovarianceEllipsoid(pos[w], buf.leftCols(deg), o);
      const int i = caller(w);
      if (e.status != EllipsoidStatus::Degenerate) {
        if (orient_by_reference && e.ellipsoid.normal.dot(normals[i]) < 0.0) flip(e.ellipsoid);
        if (propagate) {
          nrm[w] = e.ellipsoid.normal;
          usable[w] = 1;
        }
      } else if (propagate) {
        nrm[w] = Eigen::Vector3d::Zero();
        usable[w] = 0;
      }
      sink.put(i, e);
    }
  }
  if (propagate) {
    const std::vector<char> flipped = propagateOrientationInBlocks(
        nrm, usable, pos, [&](int i, const auto& f) { graph.forEach(i, f); }, o.threads);
    for (int w = 0; w < n; ++w)
      if (flipped[w]) sink.flip(caller(w));
  }
  if (graph_out) {
    graph.order = std::move(order);
    *graph_out = std::move(graph);
  }
}

}  // namespace detail

std::vector<EllipsoidEstimate> estimateCovarianceEllipsoids(const std::vector<Eigen::Vector3d>& positions,
                                                            const std::vector<Eigen::Vector3d>& normals, int k,
                                                            const CovarianceEllipsoidOptions& o,
                                                            const std::vector<std::vector<int>>* knn,
                                                            NeighborGraph* graph_out) {
  VectorSink sink(positions.size());
  SymmetricNeighborGraph graph;
  detail::estimateCovarianceEllipsoids(positions, normals, k, o, knn, sink, graph_out ? &graph : nullptr);
  if (graph_out) *graph_out = NeighborGraph::fromLists(graph.toLists());
  return std::move(sink.out);
}

}  // namespace pss
