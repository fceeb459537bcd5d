#pragma once
/** \file projection.h
 *  \brief Projection operators onto the point set surface (math.md section 3).
 *
 *  Call them through PointSetSurface::project. */
#include <pss/common/status.h>

#include <Eigen/Core>

#include <limits>
#include <string>

namespace pss {

/** \brief The projection operators of [SGP03] and [SPBG04]. */
enum class ProjectionOperator {
  Simple,            ///< q <- q + f(q) n(q): moves the iterate onto its own local plane [SGP03]
  AlmostOrthogonal,  ///< q <- x - n(q) n(q)^T (x - c(q)): the input point onto the plane at q [SPBG04 4.2]
  Orthogonal         ///< Newton onto f = 0, then x projected along the exact gradient [SPBG04]
};

/** \brief Parses "simple", "almost" / "almost_orthogonal", "orthogonal". */
ProjectionOperator projectionOperatorFromString(const std::string& name);
const char* toString(ProjectionOperator op);

/** \brief Options of the projection. */
struct ProjectionOptions {
  ProjectionOperator method = ProjectionOperator::AlmostOrthogonal;  ///< operator; almost-orthogonal is the default of the seed
  double tolerance = 1e-4;     ///< stop when a step is shorter than tolerance x local support radius
  int max_iterations = 20;     ///< iteration limit (both reference implementations use 20)
  bool compute_normal = true;  ///< exact normal grad f / |grad f| at the result (else the frame normal n(q))
  bool compute_curvature = true;  ///< principal curvatures and directions at the result (costs 2 gradients)
  /** When the (almost-)orthogonal iteration does not converge within max_iterations, go on
   *  with the simple operator from the last iterate (another max_iterations at most): the
   *  result is still a point of the surface, only not the orthogonal foot point. */
  bool fallback_to_simple = true;
};

/** \brief Outcome of one projection. On failure the last iterate is kept in \a point. */
struct ProjectionResult {
  Eigen::Vector3d point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d normal = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< exact normal, oriented like n(q)
  Eigen::Vector3d frame_normal = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< n(q) of the local frame
  double k1 = std::numeric_limits<double>::quiet_NaN();  ///< larger principal curvature (sign: positive when convex toward n)
  double k2 = std::numeric_limits<double>::quiet_NaN();  ///< smaller principal curvature
  Eigen::Vector3d direction1 = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< principal direction of k1
  Eigen::Vector3d direction2 = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< principal direction of k2
  int iterations = 0;  ///< local fits evaluated
  bool used_fallback = false;  ///< the simple operator finished what the chosen one did not
  double bias_shift = 0.0;     ///< signed move along frame_normal by the bias correction (0 when off)
  /** Largest distance (max-norm, per coordinate) of a point where the surface was evaluated
   *  from the start x: every sample the result depends on lies within reach + the largest
   *  support radius + PointSetSurface::neighborhoodMargin() of x (what a tile's halo must hold). */
  double reach = 0.0;
  PointStatus status = PointStatus::InvalidInput;
  bool ok() const { return status == PointStatus::Ok; }
  double meanCurvature() const { return 0.5 * (k1 + k2); }
};

}  // namespace pss
