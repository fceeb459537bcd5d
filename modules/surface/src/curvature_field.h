#pragma once
// Internal: a smooth mean-curvature field for the bias correction of the projection
// (SurfaceOptions::bias_correction). Not part of the public API.
#include <Eigen/Core>

#include <cstdint>
#include <unordered_map>
#include <vector>

namespace pss {
namespace detail {

/** \brief Mean-curvature vectors kappa = H n on a sparse grid of cell size h.
 *
 *  Pointwise curvature estimates at the scale of the support are noisy (on a sphere with
 *  noise of a twentieth of h, their spread is about twice the curvature itself) and heavy
 *  tailed (they divide by the eigen-gap of the frame). Each occupied cell keeps the median of
 *  the estimates in its 3 x 3 x 3 block, signed against one reference normal, which brings the
 *  spread down to a fraction of the curvature; queries interpolate trilinearly between cell
 *  centres. The vector H n does not depend on how n is oriented, so estimates from frames of
 *  either orientation combine. */
class CurvatureField {
public:
  /** \brief Builds the field.
   *  \param[in] positions where the estimates were taken
   *  \param[in] normals   unit normal of each estimate
   *  \param[in] mean_curvature H of each estimate, signed against its normal (NaN: none)
   *  \param[in] cell      cell edge (the support radius)
   *  \param[in] threads   OpenMP threads (the result does not depend on them)
   *  \param[in] min_estimates cells whose block holds fewer estimates stay empty */
  void build(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals,
             const std::vector<double>& mean_curvature, double cell, int threads, int min_estimates = 8);

  /** \brief The interpolated mean-curvature vector at x; NaN where no cell around x has one. */
  Eigen::Vector3d at(const Eigen::Vector3d& x) const;

  bool empty() const { return values_.empty(); }
  std::size_t cellCount() const { return values_.size(); }

private:
  static constexpr std::int64_t kBias = std::int64_t(1) << 20;  ///< cell coordinates in (-2^20, 2^20)
  static std::int64_t key(std::int64_t i, std::int64_t j, std::int64_t k) {
    return ((i + kBias) << 42) | ((j + kBias) << 21) | (k + kBias);
  }
  bool cellOf(const Eigen::Vector3d& x, std::int64_t c[3]) const;

  double cell_ = 1.0;
  std::unordered_map<std::int64_t, std::uint32_t> slot_;
  std::vector<Eigen::Vector3d> values_;  ///< H n per occupied cell (NaN: too few estimates)
  // Queries read a dense box of cells when it is small enough (the usual case): one index
  // computation per corner instead of a hash lookup.
  std::int64_t lo_[3] = {0, 0, 0}, dims_[3] = {0, 0, 0};
  std::vector<Eigen::Vector3d> dense_;  ///< empty: use slot_
};

}  // namespace detail
}  // namespace pss
