#pragma once
/** \file complex_ray.h
 *  \brief Ray intersection of a built point-sampled cell complex: the frontmost point of the
 *  complex (any cell) along a ray, with the cell it lies on [recon, math.md section 10].
 *
 *  The complex is the set of fixed points of its projection P (eq. 9.1), and P(y) is the
 *  nearest candidate over all cells, so |P(y) - y| estimates the distance from y to the
 *  complex. The ray is clipped to the union of the cells' boxes (CellComplex::cellBounds)
 *  and walked from its front by sphere tracing: a step of kappa |P(y) - y| (near a patch,
 *  the longer step that stays kappa |P(y) - y| above a parabola of curvature radius h / 2
 *  bending from P(y) towards the ray, so that rays passing a patch nearly parallel go on in
 *  steps of about sqrt(|P(y) - y| h)), at most
 *  max_step x the smallest h of the cells whose box holds y (a cell whose support does not
 *  reach y yet cannot be passed), or max_step x h where no cell has support. Once P(y)
 *  lands on a patch within newton_range x h and the ray meets its tangent plane at
 *  |n^T d| >= min_cosine, the ray parameter moves to the tangent plane's crossing (plane
 *  iteration, as the surface's rays, math.md section 4) when that crossing lies in the
 *  current piece of the ray (the union of the boxes), forwards no further than the longest
 *  step and CellProjection::other_distance (the rest of the complex), backwards no further
 *  than the part of the ray that the free balls of sphere tracing have cleared (so a patch
 *  passed by a long step is found again); otherwise sphere tracing goes on. A hit is a y with
 *  |P(y) - y| < tolerance x h; the reported point is P(y) itself (on the complex).
 *  The normal of a hit on a patch is the patch's normal there; a hit on a curve or a point
 *  takes the normal of the adjacent patch most facing the ray. Normals face the ray's origin. */
#include <pss/cellcomplex/cell_complex.h>

#include <Eigen/Core>

#include <limits>
#include <vector>

namespace pss {

/** \brief Options of the ray intersection of a complex ([recon]). */
struct ComplexRayOptions {
  double tolerance = 1e-9;    ///< hit when |P(y) - y| < tolerance x h of the landed cell (> 0)
  int max_steps = 400;        ///< projections per ray (>= 1); a ray that needs more is a miss (NoConvergence)
  double kappa = 0.9;         ///< sphere-tracing factor of |P(y) - y|, in (0, 1]
  double max_step = 0.5;      ///< longest step, x the smallest h of the cells whose box holds y, in (0, 1]
  double newton_range = 0.5;  ///< plane iteration once |P(y) - y| < newton_range x h of a patch (>= 0)
  double min_cosine = 1e-3;   ///< plane iteration only where |n^T d| >= min_cosine (grazing otherwise, math.md section 4), in (0, 1]
  int threads = 0;            ///< OpenMP threads of intersectRays(), 0 = all; results do not depend on it
};

/** \brief The outcome of one ray. */
struct ComplexRayHit {
  PointStatus status = PointStatus::OutOfDomain;  ///< Ok on a hit; OutOfDomain on a miss; NoConvergence past max_steps; InvalidInput
  double t = std::numeric_limits<double>::quiet_NaN();  ///< ray parameter of the hit along the unit direction
  Eigen::Vector3d point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());   ///< the hit, on the complex
  Eigen::Vector3d normal = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< unit, facing the origin
  int cell = -1;  ///< the cell the hit lies on
  int dim = -1;   ///< its dimension
  int patch = -1;  ///< the patch whose normal was taken (= cell for a hit on a patch)
  int steps = 0;   ///< projections spent on the ray
  bool hit() const { return status == PointStatus::Ok; }
};

/** \brief Casts rays against a built complex. Holds a reference to it (it must outlive the
 *  caster and stay unchanged); const and thread-safe after construction. */
class ComplexRayCaster {
public:
  /** \throws InvalidInputError when \a complex is not built or \a options are out of range */
  explicit ComplexRayCaster(const CellComplex& complex, const ComplexRayOptions& options = ComplexRayOptions());

  /** \brief The frontmost hit of the ray origin + t direction, t >= 0 (\a direction need not
   *  be unit; a zero or non-finite ray gives InvalidInput). */
  ComplexRayHit intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const;
  /** \brief intersect() for every column pair, in parallel (options().threads); identical for
   *  any thread count. \throws InvalidInputError when the column counts differ */
  std::vector<ComplexRayHit> intersectRays(const Eigen::Ref<const Eigen::Matrix3Xd>& origins,
                                           const Eigen::Ref<const Eigen::Matrix3Xd>& directions) const;

  const ComplexRayOptions& options() const { return options_; }

private:
  const CellComplex& cc_;
  ComplexRayOptions options_;
  std::vector<Eigen::Vector3d> lo_, hi_;   // per cell box
  std::vector<std::vector<int>> patches_;  // per cell: the patches whose closure holds it
  double min_h_ = 0.0;
  void patchNormal(const Eigen::Vector3d& point, const Eigen::Vector3d& dir, ComplexRayHit& hit) const;
};

}  // namespace pss
