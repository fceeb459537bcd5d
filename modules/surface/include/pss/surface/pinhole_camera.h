#pragma once
/** \file pinhole_camera.h
 *  \brief A pinhole camera on an orbit around a bounding sphere: the primary rays of a
 *  rendering (one per pixel centre), for RayIntersection. Header only. */
#include <pss/surface/ray_intersection.h>

#include <Eigen/Geometry>

#include <cmath>
#include <vector>

namespace pss {

/** \brief Pinhole camera. Pixel (i, j) is column i from the left, row j from the top. */
struct PinholeCamera {
  Eigen::Vector3d eye = Eigen::Vector3d(0, 0, 1);
  Eigen::Vector3d forward = Eigen::Vector3d(0, 0, -1);  ///< unit, towards the scene
  Eigen::Vector3d right = Eigen::Vector3d(1, 0, 0);     ///< unit, image x
  Eigen::Vector3d up = Eigen::Vector3d(0, 1, 0);        ///< unit, image y
  double tan_half_fov = std::tan(M_PI / 12);            ///< tan of half the vertical field of view
  int width = 1, height = 1;

  /** \brief A camera at \a azimuth and \a elevation (degrees, z up, azimuth from +x towards
   *  +y) looking at \a center from the distance at which the sphere of \a radius just fits
   *  the smaller image side, with a vertical field of view of \a fov_degrees. */
  static PinholeCamera orbit(const Eigen::Vector3d& center, double radius, double azimuth, double elevation,
                             int width, int height, double fov_degrees = 30.0) {
    PinholeCamera c;
    c.width = width;
    c.height = height;
    c.tan_half_fov = std::tan(0.5 * fov_degrees * M_PI / 180.0);
    const double a = azimuth * M_PI / 180.0, e = elevation * M_PI / 180.0;
    const Eigen::Vector3d toward(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
    // Half-angle of the narrower image side; the sphere's silhouette fits when sin(half) = r / dist.
    const double aspect = double(width) / double(height);
    const double half = std::atan(c.tan_half_fov * std::min(1.0, aspect));
    const double dist = 1.05 * radius / std::sin(half);
    c.eye = center + dist * toward;
    c.forward = -toward;
    Eigen::Vector3d world_up = Eigen::Vector3d::UnitZ();
    if (std::abs(c.forward.dot(world_up)) > 0.999) world_up = Eigen::Vector3d::UnitY();
    c.right = c.forward.cross(world_up).normalized();
    c.up = c.right.cross(c.forward);
    return c;
  }

  /** \brief The ray through the centre of pixel (i, j). */
  Ray ray(int i, int j) const {
    const double aspect = double(width) / double(height);
    const double x = (2.0 * (i + 0.5) / width - 1.0) * tan_half_fov * aspect;
    const double y = (1.0 - 2.0 * (j + 0.5) / height) * tan_half_fov;
    return Ray{eye, (forward + x * right + y * up).normalized()};
  }

  /** \brief All primary rays, row by row from the top. */
  std::vector<Ray> rays() const {
    std::vector<Ray> out(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
    for (int j = 0; j < height; ++j)
      for (int i = 0; i < width; ++i) out[static_cast<std::size_t>(j) * width + i] = ray(i, j);
    return out;
  }
};

}  // namespace pss
