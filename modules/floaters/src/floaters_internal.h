#pragma once
// Internal helpers of the floaters module: a uniform grid over points, rebuilt in O(n log n)
// (a sort by cell key), and a counter-based random number per (seed, particle, iteration).
#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pss {
namespace detail {

/** Hash of three 64-bit words (splitmix64 rounds): the same number for the same words on any
 *  thread, in any order. */
inline std::uint64_t mixBits(std::uint64_t a, std::uint64_t b = 0, std::uint64_t c = 0) {
  auto mix = [](std::uint64_t z) {
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  };
  return mix(mix(mix(a) ^ b) ^ c);
}

/** A number in [0, 1) from mixBits. */
inline double unitRandom(std::uint64_t a, std::uint64_t b = 0, std::uint64_t c = 0) {
  return static_cast<double>(mixBits(a, b, c) >> 11) * (1.0 / 9007199254740992.0);
}

/** Points bucketed in cubic cells of side \a cell: the indices of each occupied cell are a
 *  contiguous run of order(), in ascending index order. */
class PointGrid {
public:
  PointGrid() = default;
  void build(const std::vector<Eigen::Vector3d>& points, double cell, int threads);
  double cell() const { return cell_; }
  std::size_t cellCount() const { return cell_keys_.size(); }
  /** The colour (0..7) of occupied cell c, from the parities of its coordinates: two cells
   *  of one colour are at least one cell side apart. */
  int cellColour(std::size_t c) const {
    const std::uint64_t k = cell_keys_[c];
    return static_cast<int>(((k >> 42) & 1) | (((k >> 21) & 1) << 1) | ((k & 1) << 2));
  }
  /** The points of occupied cell c: order()[b .. e), in ascending index order. */
  void cellRun(std::size_t c, int& b, int& e) const {
    b = cell_start_[c];
    e = cell_start_[c + 1];
  }
  const std::vector<int>& order() const { return order_; }
  /** Calls f(index) for every point in the cells that overlap the ball (x, radius). */
  template <typename F>
  void forEachNear(const Eigen::Vector3d& x, double radius, F&& f) const {
    const Eigen::Vector3d lo = (x - origin_).array() / cell_ - radius / cell_, hi = (x - origin_).array() / cell_ + radius / cell_;
    const long x0 = static_cast<long>(std::floor(lo.x())), x1 = static_cast<long>(std::floor(hi.x()));
    const long y0 = static_cast<long>(std::floor(lo.y())), y1 = static_cast<long>(std::floor(hi.y()));
    const long z0 = static_cast<long>(std::floor(lo.z())), z1 = static_cast<long>(std::floor(hi.z()));
    for (long cz = z0; cz <= z1; ++cz)
      for (long cy = y0; cy <= y1; ++cy)
        for (long cx = x0; cx <= x1; ++cx) {
          int b = 0, e = 0;
          if (!range(key(cx, cy, cz), b, e)) continue;
          for (int k = b; k < e; ++k) f(order_[k]);
        }
  }

private:
  static std::uint64_t key(long x, long y, long z) {
    const std::uint64_t bias = 1u << 20, mask = (1u << 21) - 1;
    return ((static_cast<std::uint64_t>(x + bias) & mask) << 42) | ((static_cast<std::uint64_t>(y + bias) & mask) << 21) |
           (static_cast<std::uint64_t>(z + bias) & mask);
  }
  bool range(std::uint64_t k, int& b, int& e) const;

  double cell_ = 1.0;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  std::vector<std::uint64_t> cell_keys_;  ///< occupied cells, ascending
  std::vector<int> cell_start_;           ///< run of cell c: order_[cell_start_[c] .. cell_start_[c + 1])
  std::vector<int> table_;                ///< open addressing: cell index + 1 at the slot of its key, 0 = empty
  std::uint64_t table_mask_ = 0;
  std::vector<int> order_;
};

}  // namespace detail
}  // namespace pss
