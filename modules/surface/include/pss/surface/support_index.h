#pragma once
/** \file support_index.h
 *  \brief Exact "which samples' supports contain x" index (the hot path of every query).
 *
 *  A loose grid hierarchy over the supports (the seed's hierarchy over the supports, ch. 10,
 *  in its simplest exact form): level L has cells of edge c_L = c_0 2^L, and each sample is
 *  stored once, in the cell of its centre at the finest level whose cell is at least half its
 *  support box's half-extent. A support that contains x then has its centre in one of the
 *  5 x 5 x 5 cells around x's cell at its level, so a query visits 125 cells (25 row runs)
 *  per occupied level and finds every sample whose support contains x, for global, per-point and
 *  ellipsoidal supports of any size mix, without scanning all samples. The samples are meant
 *  to be stored in the index's order (order()): a cell is then a contiguous index range and a
 *  row of five cells one range, so a query streams 25 memory runs per level. Building is
 *  one sort of n keys; memory is O(n + occupied cells). */
#include <Eigen/Core>

#include <cmath>

#include <cstdint>
#include <vector>

namespace pss {

class SupportIndex {
public:
  /** \brief Cells a query reaches on each side: a sample is filed at the finest level whose
   *  cell is at least half its half-extent, and a query visits 5 x 5 x 5 cells. Smaller cells
   *  than the 3 x 3 x 3 scheme cut the candidates by about a third on surfaces. */
  static constexpr int kReach = 2;

  SupportIndex() = default;

  /** \brief A fixed frame for build(): the bounding box of the centres and the range of the
   *  half-extents of a larger sample set that the given one is part of (a tile of a cloud).
   *  Built in the frame of the whole set, a part files every one of its samples in the same
   *  level and cell as the whole would, in the same relative order, so a query that finds the
   *  same samples finds them in the same order. Without a frame the set's own is used. */
  struct Frame {
    Eigen::Vector3d lo = Eigen::Vector3d::Zero();  ///< smallest centre coordinates of the whole set
    Eigen::Vector3d hi = Eigen::Vector3d::Zero();  ///< largest centre coordinates of the whole set
    double min_extent = 0.0;  ///< smallest half-extent (largest coefficient of each box) of the whole set
    double max_extent = 0.0;  ///< largest half-extent of the whole set
  };

  /** \brief Builds the index.
   *  \param[in] centers      support centres (n)
   *  \param[in] half_extents half-extents of each support's axis-aligned box (n), positive
   *  \param[in] threads      OpenMP threads, 0 = all (the index does not depend on them)
   *  \param[in] frame        null: the frame of these centres and extents; else that of a
   *                          larger set they are part of (see Frame)
   *  \throws InvalidInputError on empty or mismatched input, a non-positive/non-finite extent,
   *  or a centre or extent outside \a frame */
  void build(const std::vector<Eigen::Vector3d>& centers, const std::vector<Eigen::Vector3d>& half_extents,
             int threads = 0, const Frame* frame = nullptr);

  /** \brief order()[k] is the input index of the k-th stored sample; ranges passed by
   *  forEachRange refer to positions k in this order. */
  const std::vector<std::int32_t>& order() const { return order_; }

  /** \brief Calls f(first, last) for contiguous ranges of positions (in order()) that
   *  together contain every sample whose support box contains x, in ascending position
   *  order. Nothing for x outside every level's grid or non-finite. */
  template <typename F>
  void forEachRange(const Eigen::Vector3d& x, F&& f) const;

  /** \brief Input indices of the candidates of x, ascending (for tests and tools). */
  std::vector<std::int32_t> candidates(const Eigen::Vector3d& x) const;

  std::size_t levelCount() const { return levels_.size(); }
  /** \brief Cell edge of the finest level. */
  double cellSize() const { return levels_.empty() ? 0.0 : levels_.front().cell; }
  std::size_t memoryBytes() const;

private:
  struct Level {
    double cell = 1.0;
    std::int64_t dims[3] = {0, 0, 0};
    std::uint32_t first = 0, last = 0;  ///< positions of this level's samples
    bool dense = true;
    std::vector<std::uint32_t> offsets;  ///< dense: per cell (+1); sparse: per occupied cell (+1)
    // Sparse levels: the occupied cells in key order, so that those of one row (y, z) are
    // consecutive; a query looks up each of its 25 rows once (not each of its 125 cells).
    std::vector<std::int32_t> cell_x;     ///< sparse: x of each occupied cell
    std::vector<std::uint32_t> row_start;  ///< sparse: first occupied cell of each occupied row (+1)
    std::vector<std::int64_t> keys;        ///< sparse: open-addressing table of occupied row keys
    std::vector<std::uint32_t> slots;      ///< sparse: row number of keys[i]
    std::uint64_t mask = 0;
    /** Range of positions of the cells x0..x1 of row (y, z), possibly empty (a == b). */
    void rowRange(std::int64_t x0, std::int64_t x1, std::int64_t y, std::int64_t z, std::uint32_t& a,
                  std::uint32_t& b) const;
  };
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  std::vector<Level> levels_;
  std::vector<std::int32_t> order_;
};

template <typename F>
void SupportIndex::forEachRange(const Eigen::Vector3d& x, F&& f) const {
  for (const Level& L : levels_) {
    const Eigen::Vector3d g = (x - origin_) / L.cell;
    if (!(g.x() > -kReach && g.y() > -kReach && g.z() > -kReach)) continue;  // also rejects NaN
    // Far beyond the grid: reject before the integer conversion, which would overflow (UB).
    if (!(g.x() < static_cast<double>(L.dims[0] + kReach) && g.y() < static_cast<double>(L.dims[1] + kReach) &&
          g.z() < static_cast<double>(L.dims[2] + kReach)))
      continue;
    const std::int64_t ix = static_cast<std::int64_t>(std::floor(g.x()));
    const std::int64_t iy = static_cast<std::int64_t>(std::floor(g.y()));
    const std::int64_t iz = static_cast<std::int64_t>(std::floor(g.z()));
    if (ix >= L.dims[0] + kReach || iy >= L.dims[1] + kReach || iz >= L.dims[2] + kReach) continue;
    constexpr std::int64_t R = kReach;
    const std::int64_t x0 = ix > R ? ix - R : 0, x1 = ix + R < L.dims[0] ? ix + R : L.dims[0] - 1;
    for (std::int64_t z = iz - R; z <= iz + R; ++z) {
      if (z < 0 || z >= L.dims[2]) continue;
      for (std::int64_t y = iy - R; y <= iy + R; ++y) {
        if (y < 0 || y >= L.dims[1]) continue;
        std::uint32_t a, b;
        L.rowRange(x0, x1, y, z, a, b);
        if (a < b) f(a, b);  // the cells of one row are adjacent in key order: one run
      }
    }
  }
}

}  // namespace pss
