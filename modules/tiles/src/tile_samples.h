#pragma once
// Private to the tiles module: what every per-tile computation shares with the whole cloud's.
#include <pss/surface/surface_samples.h>
#include <pss/tiles/tiling.h>

#include <Eigen/Core>

#include <cstdint>
#include <cstring>
#include <vector>

namespace pss {
namespace tiles {
namespace internal {

/** The neighbour search's key of a squared distance: rounded up to float (grid_knn.cpp), the
 *  order of every kNN list of the whole cloud. */
inline std::uint32_t distanceKey(double d2) {
  const float f = static_cast<float>(d2);
  std::uint32_t bits;
  std::memcpy(&bits, &f, 4);
  if (static_cast<double>(f) < d2) ++bits;
  return bits;
}

/** The samples of a tile's points as pss::setupSupports and pss::samplesFromCloud give them for
 *  the whole cloud: positions in double, the input's unit normals (when \a normals), one global
 *  \a radius (> 0) or each point's TilePoint::radius. */
inline SurfaceSamples samplesOfTile(const std::vector<TilePoint>& points, bool normals, double radius) {
  const std::size_t n = points.size();
  SurfaceSamples samples;
  samples.positions.resize(n);
  for (std::size_t i = 0; i < n; ++i) samples.positions[i] = Eigen::Vector3d(points[i].x, points[i].y, points[i].z);
  if (normals) {
    samples.normals.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d v(points[i].nx, points[i].ny, points[i].nz);
      samples.normals[i] = v / v.norm();
    }
  }
  if (radius > 0.0) {
    samples.mode = SupportMode::Global;
    samples.radius = radius;
  } else {
    samples.mode = SupportMode::PerPoint;
    samples.radii.resize(n);
    for (std::size_t i = 0; i < n; ++i) samples.radii[i] = points[i].radius;
  }
  return samples;
}

}  // namespace internal
}  // namespace tiles
}  // namespace pss
