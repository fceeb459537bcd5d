// Exact k-nearest-neighbour graph over a uniform grid of Morton blocks (see knn_tree.h).
//
// The estimation sorts its samples by Morton key of a fine cell f. A Morton block of 2^m fine
// cells per axis is then a contiguous run of that order, so a grid of cell c = 2^m f needs no
// index of its own: a hash table from block key to run is all. c is chosen near the typical
// k-th neighbour distance, so that almost every query is answered by its own cell and the 26
// around it, which are looked up once per cell and shared by all of its queries; cells that
// cannot hold a nearer point than the current k-th are skipped by their box distance.
#include <pss/common/detail/util.h>
#include "pss/common/exceptions.h"
#include "pss/common/morton.h"
#include "knn_tree.h"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

namespace pss {
namespace {

constexpr std::uint64_t kEmpty = ~std::uint64_t(0);

std::uint64_t cellKey(std::uint64_t x, std::uint64_t y, std::uint64_t z) { return mortonEncode(x, y, z); }

// Squared distances rounded up to float, so that a key's distance never understates the
// true one (the pruning tests below compare it with exact box distances).
std::uint64_t distanceKey(double d2, int j) {
  const float f = static_cast<float>(d2);
  std::uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  bits += static_cast<double>(f) < d2;  // the next float up (d2 >= 0 and finite)
  return static_cast<std::uint64_t>(bits) << 32 | static_cast<std::uint32_t>(j);
}
double keyDistance(std::uint64_t key) {
  const std::uint32_t bits = static_cast<std::uint32_t>(key >> 32);
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}
int keyIndex(std::uint64_t key) { return static_cast<int>(static_cast<std::uint32_t>(key)); }

std::uint64_t mix(std::uint64_t v) {
  v ^= v >> 33;
  v *= 0xff51afd7ed558ccdULL;
  v ^= v >> 33;
  return v;
}

// Open-addressing table: cell key -> index into the cell arrays.
class CellTable {
public:
  explicit CellTable(std::size_t cells) {
    std::size_t size = 16;
    while (size < 2 * cells) size <<= 1;
    keys_.assign(size, kEmpty);
    values_.assign(size, -1);
    mask_ = size - 1;
  }
  void insert(std::uint64_t key, int value) {
    std::size_t h = mix(key) & mask_;
    while (keys_[h] != kEmpty) h = (h + 1) & mask_;
    keys_[h] = key;
    values_[h] = value;
  }
  int find(std::uint64_t key) const {
    std::size_t h = mix(key) & mask_;
    while (keys_[h] != kEmpty) {
      if (keys_[h] == key) return values_[h];
      h = (h + 1) & mask_;
    }
    return -1;
  }

private:
  std::vector<std::uint64_t> keys_;
  std::vector<int> values_;
  std::size_t mask_ = 0;
};


// The typical k-th neighbour distance, from above: the k-th nearest of the 8k samples
// around a query in Morton order (a subset of all samples, so never below the true one).
double typicalKthDistance(const LargeVector<Eigen::Vector3d>& pos, int k, int nthreads) {
  const int n = static_cast<int>(pos.size());
  const int kk = k + 1;
  const int probes = std::min(n, 1024);
  std::vector<double> est(probes);
#pragma omp parallel num_threads(nthreads)
  {
    std::vector<double> d;
#pragma omp for schedule(static)
    for (int s = 0; s < probes; ++s) {
      const int q = static_cast<int>((static_cast<long long>(s) * n) / probes);
      const int a = std::max(0, q - 4 * kk), b = std::min(n, q + 4 * kk + 1);
      d.clear();
      for (int j = a; j < b; ++j)
        if (j != q) d.push_back((pos[j] - pos[q]).squaredNorm());
      const int r = std::min<int>(k, static_cast<int>(d.size())) - 1;
      std::nth_element(d.begin(), d.begin() + r, d.end());
      est[s] = std::sqrt(d[r]);
    }
  }
  std::nth_element(est.begin(), est.begin() + probes / 2, est.end());
  return est[probes / 2];
}

// The cells of the grid: runs of equal block key in the (sorted) order, blocks of edge
// c = 2^m fine cells.
struct BlockGrid {
  int m = 0;
  double c = 0.0;
  std::vector<std::array<std::uint32_t, 3>> cc;  // block coordinates of each cell
  std::vector<int> start;                         // first sample of each cell, then n
  std::vector<std::uint64_t> keys;
  CellTable table{0};
  std::int64_t cmax = 0;  // largest block coordinate

  int cells() const { return static_cast<int>(keys.size()); }
  int lookup(std::int64_t x, std::int64_t y, std::int64_t z) const {
    if (x < 0 || y < 0 || z < 0 || x > cmax || y > cmax || z > cmax) return -1;
    return table.find(cellKey(x, y, z));
  }
  // Squared distance from g (relative to lo) to the box of block (x, y, z).
  double boxDist(const Eigen::Vector3d& g, std::int64_t x, std::int64_t y, std::int64_t z) const {
    double s = 0.0;
    const double b[3] = {double(x), double(y), double(z)};
    for (int d = 0; d < 3; ++d) {
      const double l = b[d] * c, h = l + c;
      const double e = g(d) < l ? l - g(d) : (g(d) > h ? g(d) - h : 0.0);
      s += e * e;
    }
    return s;
  }
};

// The grid of blocks near rk for positions sorted by mortonKey(x, lo, fine); false when they
// are not in that order.
bool buildGrid(const LargeVector<Eigen::Vector3d>& pos, const Eigen::Vector3d& lo, double fine, double rk,
               BlockGrid& grid) {
  const int n = static_cast<int>(pos.size());
  // Fine cell coordinates, exactly as mortonKey computes them.
  auto fineCoord = [&](double v) {
    return static_cast<std::uint64_t>(std::min(std::max(v / fine, 0.0), 2097151.0));
  };
  // Block edge c = 2^m f closest to rk on a log scale.
  int& m = grid.m;
  if (rk > 0.0 && std::isfinite(rk)) m = std::max(0, std::min(20, static_cast<int>(std::lround(std::log2(rk / fine)))));
  grid.c = std::ldexp(fine, m);

  std::vector<std::array<std::uint32_t, 3>>& cc = grid.cc;
  std::vector<int>& start = grid.start;
  std::vector<std::uint64_t>& keys = grid.keys;
  bool sorted = true;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d g = pos[i] - lo;
    const std::array<std::uint32_t, 3> b = {static_cast<std::uint32_t>(fineCoord(g.x()) >> m),
                                            static_cast<std::uint32_t>(fineCoord(g.y()) >> m),
                                            static_cast<std::uint32_t>(fineCoord(g.z()) >> m)};
    const std::uint64_t key = cellKey(b[0], b[1], b[2]);
    if (keys.empty() || key != keys.back()) {
      if (!keys.empty() && key < keys.back()) sorted = false;
      keys.push_back(key);
      start.push_back(i);
      cc.push_back(b);
    }
  }
  if (!sorted) return false;
  start.push_back(n);
  grid.table = CellTable(keys.size());
  for (int q = 0; q < grid.cells(); ++q) grid.table.insert(keys[q], q);
  grid.cmax = std::int64_t(2097151) >> m;
  return true;
}

// A cell of the ring of 26 around a query's block.
struct Near {
  int cell;
  int ox, oy, oz;  // offset from the query's block, each in {0, 1, 2} for -1, 0, +1
};

// The occupied blocks around cell q into ring1; returns the points in the 27 blocks.
int ringOne(const BlockGrid& grid, int q, std::vector<Near>& ring1) {
  const std::int64_t cx = grid.cc[q][0], cy = grid.cc[q][1], cz = grid.cc[q][2];
  ring1.clear();
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy && !dz) continue;
        const int nc = grid.lookup(cx + dx, cy + dy, cz + dz);
        if (nc >= 0) ring1.push_back({nc, dx + 1, dy + 1, dz + 1});
      }
  int block = grid.start[q + 1] - grid.start[q];
  for (const Near& nb : ring1) block += grid.start[nb.cell + 1] - grid.start[nb.cell];
  return block;
}

// Squared distance from g to the outside of the cube of blocks within `ring` of block b.
double cubeMargin(const Eigen::Vector3d& g, const std::array<std::uint32_t, 3>& cell, int ring, double c) {
  double mg = std::numeric_limits<double>::infinity();
  const std::int64_t b[3] = {cell[0], cell[1], cell[2]};
  for (int d = 0; d < 3; ++d) {
    const double l = double(b[d] - ring) * c, h = double(b[d] + ring + 1) * c;
    mg = std::min({mg, g(d) - l, h - g(d)});
  }
  return mg * mg;
}

// The kNN of every query of every cell whose neighbours lie within three rings of blocks,
// into the rows of out; the others go to far (one list per thread).
void searchCells(const BlockGrid& grid, const LargeVector<Eigen::Vector3d>& pos, const Eigen::Vector3d& lo, int k,
                 double rk, int nthreads, NeighborGraph& out, std::vector<std::vector<int>>& far) {
  const int kk = k + 1;
  const int cells = grid.cells();
  const auto& cc = grid.cc;
  const auto& start = grid.start;
  const double c = grid.c;
  auto lookup = [&](std::int64_t x, std::int64_t y, std::int64_t z) { return grid.lookup(x, y, z); };
  auto boxDist = [&](const Eigen::Vector3d& g, std::int64_t x, std::int64_t y, std::int64_t z) {
    return grid.boxDist(g, x, y, z);
  };
  // Box distances come from a different rounding than point distances: a hair of slack so
  // that a point on a cell face is never pruned.
  const double slack = 1.0 + 1e-9;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  constexpr int kMaxRing = 3;

#pragma omp parallel num_threads(nthreads)
  {
    // Candidates as (float bits of the squared distance, index) in one integer: the order of
    // the keys is the lexicographic order of (distance, index), and integers select fast.
    std::vector<std::uint64_t> cand(1024);
    int count = 0;
    // (A floor of a quarter block keeps tau growing where rk is 0: many repeated points.)
    const double tau_min = 0.0625 * c * c;
    const double tau0 = std::max(2.25 * rk * rk, tau_min);
    double tau = tau0;
    std::vector<double> cd(1024);
    std::vector<int> cj(1024);
    std::vector<Near> ring1;
    ring1.reserve(27);
    std::vector<int>& my_far = far[omp_get_thread_num()];
#pragma omp for schedule(dynamic, 64)
    for (int q = 0; q < cells; ++q) {
      const std::int64_t cx = cc[q][0], cy = cc[q][1], cz = cc[q][2];
      // Fewer than k + 1 points in the cell's block of 27: its queries are isolated (outliers,
      // a sparse background): all of them to the k-d tree at once.
      if (ringOne(grid, q, ring1) < kk) {
        for (int i = start[q]; i < start[q + 1]; ++i) my_far.push_back(i);
        continue;
      }
      for (int i = start[q]; i < start[q + 1]; ++i) {
        const Eigen::Vector3d& p = pos[i];
        const Eigen::Vector3d g = p - lo;
        // Candidates within tau (squared) of p, compacted without branches; tau starts from
        // the previous query's k+1-th distance (Morton neighbours: about the same) and grows
        // until k + 1 candidates are in. Every point within tau is a candidate, so the k + 1
        // smallest of the candidates are the k + 1 smallest of the searched cells.
        int r = 1;
        auto scanCell = [&](int cell) {
          const int j1 = start[cell + 1];
          if (count + (j1 - start[cell]) + 1 > static_cast<int>(cd.size())) {
            cd.resize(2 * (count + j1 - start[cell] + 1));
            cj.resize(cd.size());
          }
          for (int j = start[cell]; j < j1; ++j) {  // branch-free compaction
            const double d = (pos[j] - p).squaredNorm();
            cd[count] = d;
            cj[count] = j;
            count += d <= tau;
          }
        };
        auto scanRing = [&](int ring) {
          if (ring == 1) {
            scanCell(q);
            // Box distance of a ring-1 block: per axis, 0 inside the query's own slab, else the
            // distance to the face of the query's block on that side.
            double e[3][3];
            const std::int64_t b[3] = {cx, cy, cz};
            for (int d = 0; d < 3; ++d) {
              const double l = double(b[d]) * c - g(d), h = g(d) - double(b[d] + 1) * c;
              e[d][0] = l > 0 ? 0.0 : l * l;
              e[d][1] = 0.0;
              e[d][2] = h > 0 ? 0.0 : h * h;
            }
            const double bound = tau * slack;
            for (const Near& nb : ring1)
              if (e[0][nb.ox] + e[1][nb.oy] + e[2][nb.oz] <= bound) scanCell(nb.cell);
            return;
          }
          for (std::int64_t z = cz - ring; z <= cz + ring; ++z)
            for (std::int64_t y = cy - ring; y <= cy + ring; ++y)
              for (std::int64_t x = cx - ring; x <= cx + ring; ++x) {
                if (std::max({std::abs(x - cx), std::abs(y - cy), std::abs(z - cz)}) != ring) continue;
                if (boxDist(g, x, y, z) > tau * slack) continue;
                const int nc = lookup(x, y, z);
                if (nc >= 0) scanCell(nc);
              }
        };
        // Done when no point outside the searched cube of blocks can be nearer.
        auto margin = [&](int ring) { return cubeMargin(g, cc[q], ring, c); };
        double worst = 0.0;
        bool found = false;
        for (;;) {
          count = 0;
          for (int ring = 1; ring <= r; ++ring) scanRing(ring);
          if (count >= kk) {
            if (static_cast<int>(cand.size()) < count) cand.resize(count);
            for (int a = 0; a < count; ++a) cand[a] = distanceKey(cd[a], cj[a]);
            std::nth_element(cand.begin(), cand.begin() + (kk - 1), cand.begin() + count);
            worst = keyDistance(cand[kk - 1]);
            // Beyond the searched cube a point may be nearer than the k+1-th: one more ring.
            if (worst * slack <= margin(r)) {
              found = true;
              break;
            }
            if (r == kMaxRing) break;
            ++r;
            tau = worst;  // exact bound now: only the ring is missing
          } else if (tau < kInf) {
            tau = kInf;  // fewer than k + 1 within tau: take every point of the searched cube
          } else {
            if (r == kMaxRing) break;  // the whole cube holds fewer than k + 1
            ++r;
          }
        }
        if (!found) {
          my_far.push_back(i);
          tau = tau0;
          continue;
        }
        tau = std::max(worst * 1.5, tau_min);
        std::sort(cand.begin(), cand.begin() + (kk - 1));
        int* list = out.indices.data() + static_cast<std::size_t>(i) * k;
        int w = 0;
        for (int a = 0; a < kk && w < k; ++a)
          if (keyIndex(cand[a]) != i) list[w++] = keyIndex(cand[a]);
      }
    }
  }
}

// The far queries \a rest (ascending): a scan over all samples each when they are few (outliers
// of a scan: cheaper than building a tree), else the k-d tree (a sparse background).
void answerFarQueries(const LargeVector<Eigen::Vector3d>& pos, int k, int threads, const std::vector<int>& rest,
                      NeighborGraph& out) {
  const int n = static_cast<int>(pos.size());
  const int kk = k + 1;
  const int nthreads = detail::threadCount(threads);
  if (static_cast<double>(rest.size()) * n > 3.2e7) {
    detail::kNearestNeighborsByTree(pos, k, threads, &rest, out);
    return;
  }
#pragma omp parallel num_threads(nthreads)
  {
    std::vector<std::uint64_t> all(n);
#pragma omp for schedule(dynamic, 1)
    for (int f = 0; f < static_cast<int>(rest.size()); ++f) {
      const int i = rest[f];
      for (int j = 0; j < n; ++j) all[j] = distanceKey((pos[j] - pos[i]).squaredNorm(), j);
      std::nth_element(all.begin(), all.begin() + (kk - 1), all.end());
      std::sort(all.begin(), all.begin() + kk);
      int* list = out.indices.data() + static_cast<std::size_t>(i) * k;
      int w = 0;
      for (int a = 0; a < kk && w < k; ++a)
        if (keyIndex(all[a]) != i) list[w++] = keyIndex(all[a]);
    }
  }
}

}  // namespace

namespace detail {

NeighborGraph kNearestNeighborGraphOnGrid(const LargeVector<Eigen::Vector3d>& pos, int k, int threads,
                                          const Eigen::Vector3d& lo, double fine) {
  const int n = static_cast<int>(pos.size());
  if (n == 0) throw InvalidInputError("kNearestNeighborGraph: the point set is empty");
  if (k < 1 || k >= n)
    throw InvalidInputError("kNearestNeighborGraph: k = " + std::to_string(k) + " must be in [1, " +
                            std::to_string(n - 1) + "] for " + std::to_string(n) + " points");
  const int nthreads = detail::threadCount(threads);
  NeighborGraph out;
  out.offsets.resize(n + 1);
  for (int i = 0; i <= n; ++i) out.offsets[i] = i * k;
  out.indices.assign(static_cast<std::size_t>(n) * k, 0);

  const double rk = typicalKthDistance(pos, k, nthreads);
  BlockGrid grid;
  if (!buildGrid(pos, lo, fine, rk, grid)) {  // not the order this grid needs: the tree answers everything
    kNearestNeighborsByTree(pos, k, threads, nullptr, out);
    return out;
  }
  std::vector<std::vector<int>> far(nthreads);
  searchCells(grid, pos, lo, k, rk, nthreads, out, far);
  std::vector<int> rest;
  for (const auto& f : far) rest.insert(rest.end(), f.begin(), f.end());
  if (rest.empty()) return out;
  std::sort(rest.begin(), rest.end());
  answerFarQueries(pos, k, threads, rest, out);
  return out;
}

}  // namespace detail
}  // namespace pss
