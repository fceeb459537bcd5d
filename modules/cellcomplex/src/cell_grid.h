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
  }

  const std::vector<Eigen::Vector3d>& points() const { return points_; }

  /** Calls f(index, squared distance) for every sample with |y - p| < h. */
  template <typename F>
  void forEachInBall(const Eigen::Vector3d& y, F&& f) const {
    const double h2 = h_ * h_;
    const Eigen::Vector3d g = (y - origin_) * inv_;
    if (!g.allFinite()) return;
    // Grid coordinates count from the samples' minimum corner (21 bits per axis; build()
    // rejects cells wider than that); queries far outside the grid have no samples near them.
    long c[3];
    for (int a = 0; a < 3; ++a) {
      const double v = std::floor(g(a));
      if (v < -2.0 || v > double(kMax)) return;
      c[a] = long(v);
    }
    for (long dz = -1; dz <= 1; ++dz)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dx = -1; dx <= 1; ++dx) {
          const long ix = c[0] + dx, iy = c[1] + dy, iz = c[2] + dz;
          if (ix < 0 || iy < 0 || iz < 0 || ix > kMax || iy > kMax || iz > kMax) continue;
          const std::uint64_t k = pack(ix, iy, iz);
          const auto it = std::lower_bound(keys_.begin(), keys_.end(), k);
          if (it == keys_.end() || *it != k) continue;
          const std::size_t slot = std::size_t(it - keys_.begin());
          for (int s = starts_[slot]; s < starts_[slot + 1]; ++s) {
            const int i = index_[s];
            const double d2 = (points_[i] - y).squaredNorm();
            if (d2 < h2) f(i, d2);
          }
        }
  }

  static constexpr long kMax = (1L << 21) - 1;  ///< grid cells per axis

private:
  Eigen::Vector3d coordD(const Eigen::Vector3d& p) const { return (p - origin_) * inv_; }
  std::uint64_t keyOfCoords(const Eigen::Vector3d& g) const {
    long c[3];
    for (int a = 0; a < 3; ++a) c[a] = std::min(kMax, std::max(0L, long(std::floor(g(a)))));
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
};

}  // namespace detail
}  // namespace pss
