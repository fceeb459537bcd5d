#pragma once
// Internal: a uniform grid over the samples of one cell, cell edge = the cell's support
// radius h, so a ball of radius h around any point touches at most 3 x 3 x 3 grid cells.
// Sparse: the occupied grid cells are kept as sorted keys, each with a contiguous run of
// sample indices, so memory is O(samples) whatever the extent. Visiting order is fixed
// (keys in a fixed order, indices ascending), which keeps the sums deterministic.
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

namespace pss {
namespace detail {

class CellGrid {
public:
  CellGrid(const std::vector<Eigen::Vector3d>& points, double h) : points_(points), h_(h) {
    origin_ = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    for (const auto& p : points_) origin_ = origin_.cwiseMin(p);
    inv_ = 1.0 / h_;
    std::vector<std::pair<std::uint64_t, int>> keyed(points_.size());
    for (std::size_t i = 0; i < points_.size(); ++i) keyed[i] = {keyFromPoint(points_[i]), int(i)};
    std::sort(keyed.begin(), keyed.end());
    index_.resize(keyed.size());
    for (std::size_t i = 0; i < keyed.size(); ++i) {
      index_[i] = keyed[i].second;
      if (keys_.empty() || keys_.back() != keyed[i].first) {
        keys_.push_back(keyed[i].first);
        starts_.push_back(int(i));
      }
    }
    starts_.push_back(int(keyed.size()));
    for (int a = 0; a < 3; ++a) {
      lo_[a] = kMax;
      hi_[a] = -1;
    }
    for (const std::uint64_t k : keys_)
      for (int a = 0; a < 3; ++a) {
        const long v = long((k >> (21 * a)) & kMask);
        lo_[a] = std::min(lo_[a], v);
        hi_[a] = std::max(hi_[a], v);
      }
  }

  const std::vector<Eigen::Vector3d>& points() const { return points_; }

  /** Calls f(index, squared distance) for every sample with |y - p| < h, in a fixed order
   *  (a callback returning bool stops the visit by returning true):
   *  grid cells by (z, y, x) around y's cell, indices ascending within a cell. Grid cells
   *  that cannot hold such a sample (outside the occupied range, or farther than h from y
   *  by a margin that covers the rounding of the keys) are not visited; they would add
   *  nothing, so the calls and their order are those of a visit of all 27 cells. */
  template <typename F>
  void forEachInBall(const Eigen::Vector3d& y, F&& f) const {
    const double h2 = h_ * h_;
    const Eigen::Vector3d g = (y - origin_) * inv_;
    if (!g.allFinite()) return;
    // Grid coordinates count from the samples' minimum corner (21 bits per axis; build()
    // rejects cells wider than that); queries far outside the grid have no samples near them.
    long c[3];
    double near[3][3];  // per axis and offset -1, 0, +1: squared distance to that slab, in grid units
    for (int a = 0; a < 3; ++a) {
      const double v = std::floor(g(a));
      if (v < -2.0 || v > double(kMax)) return;
      c[a] = long(v);
      if (c[a] + 1 < lo_[a] || c[a] - 1 > hi_[a]) return;  // no occupied cell in reach
      const double fr = g(a) - v;
      near[a][0] = fr * fr;
      near[a][1] = 0.0;
      near[a][2] = (1.0 - fr) * (1.0 - fr);
    }
    constexpr double kReach = 1.0 + 1e-6;  // > 1: a sample keyed into a cell by rounding is never missed
    std::vector<std::uint64_t>::const_iterator from = keys_.begin();
    for (long dz = -1; dz <= 1; ++dz) {
      const long iz = c[2] + dz;
      if (iz < lo_[2] || iz > hi_[2]) continue;
      const double nz = near[2][dz + 1];
      if (nz > kReach) continue;
      for (long dy = -1; dy <= 1; ++dy) {
        const long iy = c[1] + dy;
        if (iy < lo_[1] || iy > hi_[1]) continue;
        const double nzy = nz + near[1][dy + 1];
        if (nzy > kReach) continue;
        // The row's cells ix - 1 .. ix + 1 are consecutive keys: one search per row.
        const long x0 = std::max(c[0] - 1, lo_[0]), x1 = std::min(c[0] + 1, hi_[0]);
        if (x0 > x1) continue;
        from = std::lower_bound(from, keys_.end(), pack(x0, iy, iz));
        const std::uint64_t last = pack(x1, iy, iz);
        for (auto it = from; it != keys_.end() && *it <= last; ++it) {
          const long ix = long(*it & kMask);
          if (nzy + near[0][ix - c[0] + 1] > kReach) continue;
          const std::size_t slot = std::size_t(it - keys_.begin());
          for (int s = starts_[slot]; s < starts_[slot + 1]; ++s) {
            const int i = index_[s];
            const double d2 = (points_[i] - y).squaredNorm();
            if (d2 < h2) {
              if constexpr (std::is_same_v<decltype(f(i, d2)), bool>) {
                if (f(i, d2)) return;  // the caller has seen enough
              } else {
                f(i, d2);
              }
            }
          }
        }
      }
    }
  }

  /** Whether \a points span at most kMax - 2 cells of edge \a h on every axis (a grid over
   *  them finds every sample within h; beyond, far samples share the last cell). */
  static bool fits(const std::vector<Eigen::Vector3d>& points, double h) {
    if (points.empty()) return true;
    Eigen::Vector3d lo = points.front(), hi = points.front();
    for (const auto& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    return ((hi - lo) / h).maxCoeff() <= double(kMax - 2);
  }

  /** Whether some sample lies within h of y. */
  bool anyInBall(const Eigen::Vector3d& y) const {
    bool any = false;
    forEachInBall(y, [&any](int, double) { return any = true; });
    return any;
  }

  static constexpr long kMax = (1L << 21) - 1;  ///< grid cells per axis
  static constexpr std::uint64_t kMask = std::uint64_t(kMax);

private:
  Eigen::Vector3d coordD(const Eigen::Vector3d& p) const { return (p - origin_) * inv_; }
  std::uint64_t keyOfCoords(const Eigen::Vector3d& g) const {
    long c[3];
    // Clamped as a double first: a coordinate beyond the range of long (a caller that did not
    // bound the span, see fits()) must not overflow the conversion.
    for (int a = 0; a < 3; ++a) c[a] = long(std::clamp(std::floor(g(a)), 0.0, double(kMax)));
    return pack(c[0], c[1], c[2]);
  }
  std::uint64_t keyFromPoint(const Eigen::Vector3d& p) const { return keyOfCoords(coordD(p)); }
  static std::uint64_t pack(long x, long y, long z) {
    return (std::uint64_t(z) << 42) | (std::uint64_t(y) << 21) | std::uint64_t(x);
  }

  std::vector<Eigen::Vector3d> points_;
  double h_;
  double inv_ = 1.0;
  Eigen::Vector3d origin_;
  std::vector<std::uint64_t> keys_;
  std::vector<int> starts_;
  std::vector<int> index_;
  long lo_[3], hi_[3];  // range of the occupied grid coordinates per axis (empty: lo > hi)
};

}  // namespace detail
}  // namespace pss
