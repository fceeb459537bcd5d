#pragma once
/** \file pinhole_camera.h
 *  \brief A pinhole camera: on an orbit around a bounding sphere under a chosen up axis, at
 *  a point looking at another, or at a range sensor's pose with intrinsics fitted to its
 *  organized grid; the primary rays of a rendering (one per pixel), for RayIntersection. */
#include <pss/surface/ray_intersection.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstddef>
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
  /** Intrinsics in pixels, used instead of tan_half_fov when fx > 0: the ray of pixel (i, j)
   *  passes the image plane at unit distance at x = (i - cx) / fx, y = -(j - cy) / fy (PCL's
   *  organized-cloud convention: integer pixel coordinates at the pixel centres). */
  double fx = 0, fy = 0, cx = 0, cy = 0;

  /** \brief A unit vector along +-x, +-y or +-z: \a axis 0, 1, 2 and \a sign +1 or -1. */
  static Eigen::Vector3d axis(int axis, int sign) {
    Eigen::Vector3d a = Eigen::Vector3d::Zero();
    a[axis] = sign < 0 ? -1.0 : 1.0;
    return a;
  }

  /** \brief A camera at \a eye looking at \a target, with image up as close to \a world_up as
   *  the view allows (another axis when the view is along it). */
  static PinholeCamera lookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& world_up,
                              int width, int height, double fov_degrees = 30.0) {
    PinholeCamera c;
    c.width = width;
    c.height = height;
    c.tan_half_fov = std::tan(0.5 * fov_degrees * M_PI / 180.0);
    c.eye = eye;
    const Eigen::Vector3d v = target - eye;
    c.forward = v.norm() > 0 ? Eigen::Vector3d(v.normalized()) : Eigen::Vector3d(-world_up.normalized());
    c.setUp(world_up);
    return c;
  }

  /** \brief right and up from forward and the wanted \a world_up (kept right-handed). */
  void setUp(const Eigen::Vector3d& world_up) {
    Eigen::Vector3d u = world_up.normalized();
    if (std::abs(forward.dot(u)) > 0.999)  // looking along the up axis: y (or z for an up far from z)
      u = std::abs(u.z()) > 0.5 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
    right = forward.cross(u).normalized();
    up = right.cross(forward);
  }

  /** \brief A camera at \a azimuth and \a elevation (degrees) looking at \a center from the
   *  distance at which the sphere of \a radius just fits the smaller image side, with a
   *  vertical field of view of \a fov_degrees, image up along \a world_up. Elevation is
   *  measured from the plane normal to world_up; azimuth turns about world_up from the first
   *  of the cyclic axes after it (z up: from +x towards +y; y up: from +z towards +x; x up:
   *  from +y towards +z), so that z up gives the classic orbit. */
  static PinholeCamera orbit(const Eigen::Vector3d& center, double radius, double azimuth, double elevation,
                             int width, int height, double fov_degrees = 30.0,
                             const Eigen::Vector3d& world_up = Eigen::Vector3d::UnitZ()) {
    PinholeCamera c;
    c.width = width;
    c.height = height;
    c.tan_half_fov = std::tan(0.5 * fov_degrees * M_PI / 180.0);
    const double a = azimuth * M_PI / 180.0, e = elevation * M_PI / 180.0;
    const Eigen::Vector3d u = world_up.normalized();
    // e1, e2, u right-handed; for the coordinate axes e1 is the next cyclic axis.
    const Eigen::Vector3d au = u.cwiseAbs();
    const int k = au[2] >= au[0] && au[2] >= au[1] ? 2 : au[1] >= au[0] ? 1 : 0;
    Eigen::Vector3d e1 = axis((k + 1) % 3, 1);
    e1 = (e1 - e1.dot(u) * u).normalized();
    const Eigen::Vector3d e2 = u.cross(e1);
    const Eigen::Vector3d toward = std::cos(e) * std::cos(a) * e1 + std::cos(e) * std::sin(a) * e2 + std::sin(e) * u;
    // Half-angle of the narrower image side; the sphere's silhouette fits when sin(half) = r / dist.
    const double aspect = double(width) / double(height);
    const double half = std::atan(c.tan_half_fov * std::min(1.0, aspect));
    const double dist = 1.05 * radius / std::sin(half);
    c.eye = center + dist * toward;
    c.forward = -toward;
    c.setUp(u);
    return c;
  }

  /** \brief The camera of a range sensor in the frame of its organized cloud (PCL's sensor
   *  convention: at the origin, looking along +z, image x along +x, image rows along +y),
   *  with intrinsics fx, fy, cx, cy fitted by least squares to the grid: pixel (i, j) holds
   *  the point whose x/z and y/z map to (i, j). \a points is row-major, width x height,
   *  NaN where the sensor saw nothing. Returns false (and the camera with a 58 degree field of
   *  view, the Kinect's) when fewer than 16 finite points with z > 0 or a degenerate fit. */
  static bool sensor(const std::vector<Eigen::Vector3d>& points, int width, int height, PinholeCamera& c) {
    c = PinholeCamera();
    c.width = width;
    c.height = height;
    c.eye = Eigen::Vector3d::Zero();
    c.forward = Eigen::Vector3d::UnitZ();
    c.right = Eigen::Vector3d::UnitX();
    c.up = -Eigen::Vector3d::UnitY();
    c.tan_half_fov = std::tan(0.5 * 58.0 * M_PI / 180.0) * std::min(1.0, double(height) / double(width));
    // Column i against u = x / z, row j against v = y / z: two straight-line fits.
    double n = 0, su = 0, suu = 0, si = 0, sui = 0, sv = 0, svv = 0, sj = 0, svj = 0;
    for (int j = 0; j < height; ++j)
      for (int i = 0; i < width; ++i) {
        const Eigen::Vector3d& p = points[static_cast<std::size_t>(j) * width + i];
        if (!p.allFinite() || !(p.z() > 0)) continue;
        const double u = p.x() / p.z(), v = p.y() / p.z();
        n += 1, su += u, suu += u * u, si += i, sui += u * i, sv += v, svv += v * v, sj += j, svj += v * j;
      }
    if (n < 16) return false;
    const double du = n * suu - su * su, dv = n * svv - sv * sv;
    if (!(du > 1e-12 * n * n) || !(dv > 1e-12 * n * n)) return false;
    const double fx = (n * sui - su * si) / du, fy = (n * svj - sv * sj) / dv;
    if (!(fx > 0) || !(fy > 0) || !std::isfinite(fx) || !std::isfinite(fy)) return false;
    c.fx = fx, c.fy = fy;
    c.cx = (si - fx * su) / n, c.cy = (sj - fy * sv) / n;
    c.tan_half_fov = 0.5 * height / fy;
    return true;
  }

  /** \brief The ray through the centre of pixel (i, j) (through its intrinsic coordinates
   *  when fx > 0). */
  Ray ray(int i, int j) const {
    if (fx > 0) return Ray{eye, (forward + ((i - cx) / fx) * right - ((j - cy) / fy) * up).normalized()};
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
