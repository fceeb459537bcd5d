#pragma once
// Internal: the per-thread buffers of the ray intersection, shared by its stages (grid planes,
// grid walk, hierarchy traversal, per-ray surface queries).
#include "pss/surface/point_set_surface.h"
#include "pss/surface/ray_intersection.h"

#include <utility>
#include <vector>

namespace pss {
namespace detail {

/** Per-thread buffers of the traversal (reused, so a ray allocates nothing). */
struct RayWorkspace {
  std::vector<RayInterval> pending;
  std::vector<std::pair<double, double>> crossings;  ///< grid walk: (t, weight) of the run's cell planes
  PointSetSurface::Neighborhood neighborhood;  ///< the surface queries of one ray (or one grid plane)
};

/** The calling thread's buffers. */
inline RayWorkspace& rayWorkspace() {
  static thread_local RayWorkspace w;
  return w;
}

}  // namespace detail
}  // namespace pss
