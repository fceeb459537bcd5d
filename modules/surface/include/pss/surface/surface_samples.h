#pragma once
/** \file surface_samples.h
 *  \brief The samples a point set surface is built from, as plain Eigen data. */
#include <Eigen/Core>
#include <Eigen/StdVector>

#include <vector>

namespace pss {

/** \brief How the supports of the samples are given (seed 8.1, 8.5, 8.6). */
enum class SupportMode {
  Global,     ///< one radius h for every sample (eq. 8.1)
  PerPoint,   ///< a radius h_i per sample (eq. 8.5)
  Ellipsoid   ///< an ellipsoid H_i per sample (eq. 8.6)
};

/** \brief Positions, optional normals and supports. World coordinates, double precision. */
struct SurfaceSamples {
  std::vector<Eigen::Vector3d> positions;
  /** Unit normals, one per sample, or empty. Oriented normals allow the signed variants. */
  std::vector<Eigen::Vector3d> normals;
  SupportMode mode = SupportMode::Global;
  double radius = 0.0;          ///< Global: the support radius h
  std::vector<double> radii;    ///< PerPoint: h_i
  /** Ellipsoid: M_i = H_i^{-1}; rows are the axes divided by their half-lengths. */
  std::vector<Eigen::Matrix3d, Eigen::aligned_allocator<Eigen::Matrix3d>> inverse_transforms;

  std::size_t size() const { return positions.size(); }
  bool hasNormals() const { return !normals.empty(); }
};

}  // namespace pss
