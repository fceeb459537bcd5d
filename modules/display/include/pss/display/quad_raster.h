#pragma once
/** \file quad_raster.h
 *  \brief The valid quads of the adaptive display sampling (seed ch. 10) and their software
 *  rasterisation into a test map: a per-pixel depth and interpolated normal buffer with
 *  backface culling and the seed's stricter rule (a quad is dropped when any corner normal
 *  faces away from the eye). What a GPU does with the quads, on the CPU, so that the
 *  sampling is testable and measurable without a window. */
#include <pss/surface/pinhole_camera.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace pss {

/** \brief A valid quad: a bilinear object-space patch through four ray hits with their exact
 *  normals. Corners in the order (x0, y0), (x1, y0), (x1, y1), (x0, y1) of the image footprint
 *  of the view that made it; normals unit and turned towards that view's eye. */
struct DisplayQuad {
  Eigen::Vector3d corner[4];
  Eigen::Vector3d normal[4];
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  ///< footprint: pixel centres x0..x1, y0..y1 of the making view
  std::uint64_t frame = 0;             ///< the view (render() call) that made it, from 0
};

/** \brief A test map: per pixel the nearest depth along the view direction (+inf: uncovered),
 *  the interpolated unit normal and the index of the quad that covers it (-1: none). */
struct TestMap {
  int width = 0, height = 0;
  std::vector<float> depth;
  std::vector<Eigen::Vector3f> normal;
  std::vector<std::int32_t> quad;
  TestMap() = default;
  TestMap(int w, int h)
      : width(w), height(h), depth(static_cast<std::size_t>(w) * h, std::numeric_limits<float>::infinity()),
        normal(static_cast<std::size_t>(w) * h, Eigen::Vector3f::Zero()), quad(static_cast<std::size_t>(w) * h, -1) {}
  bool covered(int x, int y) const { return quad[static_cast<std::size_t>(y) * width + x] >= 0; }
};

/** \brief Image position (pixel coordinates, pixel centres at integers, as PinholeCamera::ray)
 *  and depth along forward of the world point \a p; false behind (or at) the eye. */
bool projectPoint(const PinholeCamera& camera, const Eigen::Vector3d& p, Eigen::Vector2d& pixel, double& depth);

/** \brief The seed's stricter rule: true when any corner normal faces away from \a eye
 *  (n . (eye - corner) <= 0). */
bool facesAway(const DisplayQuad& quad, const Eigen::Vector3d& eye);

/** \brief Rasterises \a quad (two triangles, (0, 1, 2) and (0, 2, 3)) into \a map under the
 *  view of \a camera with index \a id: pixels whose centres lie inside (edges included) get
 *  the perspective-correct depth and normalised normal, where nearer than what the map holds.
 *  Back-facing triangles (their projected winding reversed against the making view's) and
 *  quads with a corner behind the eye are skipped; the stricter rule is facesAway(), left to
 *  the caller. Returns the number of pixels written. */
std::size_t rasterizeQuad(const DisplayQuad& quad, const PinholeCamera& camera, std::int32_t id, TestMap& map);

}  // namespace pss
