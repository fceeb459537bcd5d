#pragma once
/** \file support_index.h
 *  \brief Exact "which samples' supports contain x" index (the hot path of every query).
 *
 *  A uniform grid over the bounding boxes of the supports: every sample is registered in
 *  each cell its support box overlaps, so the candidates for a point x are exactly the list
 *  of the one cell that contains x (one hash probe, no traversal, no re-query radius).
 *  Exact for global, per-point and ellipsoidal supports of any elongation: a sample is a
 *  candidate wherever its box, hence its ellipsoid, reaches. The seed builds a hierarchy over
 *  the supports for this (ch. 10); for query points on or near a surface the grid answers
 *  with fewer memory touches, and its cell size adapts to the supports (median box size,
 *  grown when the registration count would exceed a memory budget). */
#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace pss {

class SupportIndex {
public:
  /** \brief A contiguous list of candidate sample indices. */
  struct Span {
    const std::int32_t* first = nullptr;
    const std::int32_t* last = nullptr;
    const std::int32_t* begin() const { return first; }
    const std::int32_t* end() const { return last; }
    std::size_t size() const { return static_cast<std::size_t>(last - first); }
    bool empty() const { return first == last; }
  };

  SupportIndex() = default;

  /** \brief Builds the index.
   *  \param[in] centers      support centres (n)
   *  \param[in] half_extents half-extents of each support's axis-aligned box (n)
   *  \param[in] cell_size    grid cell edge; <= 0 chooses the median largest half-extent
   *  \param[in] max_registrations_per_sample memory budget: the cell size grows until the
   *             average number of cells per sample is at most this */
  void build(const std::vector<Eigen::Vector3d>& centers, const std::vector<Eigen::Vector3d>& half_extents,
             double cell_size = 0.0, double max_registrations_per_sample = 48.0);

  /** \brief Samples whose support box overlaps the cell containing x (a superset of the
   *  samples whose support contains x; sorted ascending). Empty far from every support. */
  Span candidates(const Eigen::Vector3d& x) const;

  /** \brief Cell key of x, or -1 outside the grid: equal keys mean equal candidate lists. */
  std::int64_t cellKey(const Eigen::Vector3d& x) const;

  double cellSize() const { return cell_; }
  std::size_t cellCount() const { return offsets_.empty() ? 0 : offsets_.size() - 1; }
  bool isDense() const { return dense_; }
  std::size_t registrationCount() const { return entries_.size(); }
  std::size_t memoryBytes() const;

private:
  std::int64_t slot(std::int64_t key) const;

  double cell_ = 1.0;
  bool dense_ = true;  ///< offsets_ indexed by cell key directly (small grids), else hashed
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  std::int64_t dims_[3] = {0, 0, 0};
  // Open-addressing hash table (linear probing) from a cell key to its range in entries_.
  std::vector<std::int64_t> keys_;     ///< -1 = empty slot
  std::vector<std::uint32_t> values_;  ///< index into offsets_
  std::uint64_t mask_ = 0;
  std::vector<std::uint32_t> offsets_;  ///< CSR offsets, one per occupied cell + 1
  std::vector<std::int32_t> entries_;   ///< sample indices per cell
};

}  // namespace pss
