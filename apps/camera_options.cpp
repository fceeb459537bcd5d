// Body of camera_options.h: the camera options of pss_render and pss_viewer.
#include "camera_options.h"
#include "drawing.h"  // shortNumber

#include <pss/common/detail/util.h>

#include <pcl/console/print.h>

#include <cmath>
#include <cstdio>
#include <sstream>

namespace pss {
namespace tools {

using namespace pcl::console;

std::vector<double> parseNumbers(const std::string& option, const std::string& v, std::size_t lo, std::size_t hi) {
  std::vector<double> out;
  std::string item;
  std::stringstream ss(v);
  while (std::getline(ss, item, ',')) out.push_back(parseDouble(option, item));
  if (out.size() < lo || out.size() > hi)
    throw UsageError("option " + option + ": '" + v + "' needs " +
                     (lo == hi ? std::to_string(lo) : std::to_string(lo) + " or " + std::to_string(hi)) +
                     " comma-separated numbers");
  for (double x : out)
    if (!std::isfinite(x)) throw UsageError("option " + option + ": '" + v + "' has a non-finite number");
  return out;
}

void CameraSettings::addTo(OptionParser& parser) {
  for (const char* size : {"-width", "-height"})
    parser.value(size, [this](const std::string& a, const std::string& v) {
      const int n = parseInt(a, v);
      if (n < 1 || n > 16384) throw UsageError("option " + a + ": " + v + " must be in [1, 16384]");
      (a == "-width" ? width : height) = n;
      size_given = true;
    });
  parser.value("-view", [this](const std::string& a, const std::string& v) {
    if (v == "orbit") view = View::Orbit;
    else if (v == "sensor") view = View::Sensor;
    else throw UsageError("option " + a + ": '" + v + "' is not orbit or sensor");
  });
  parser.value("-up", [this](const std::string& a, const std::string& v) {
    std::string axis = pss::detail::toLower(v);
    up_sign = 1;
    if (!axis.empty() && (axis[0] == '-' || axis[0] == '+')) {
      up_sign = axis[0] == '-' ? -1 : 1;
      axis = axis.substr(1);
    }
    if (axis != "x" && axis != "y" && axis != "z") throw UsageError("option " + a + ": '" + v + "' is not x, y, z, -x, -y or -z");
    up_axis = axis[0] - 'x';
  });
  parser.value("-from", [this](const std::string& a, const std::string& v) {
    const std::vector<double> x = parseNumbers(a, v, 3, 3);
    from = Eigen::Vector3d(x[0], x[1], x[2]);
    has_from = true;
  });
  parser.value("-look_at", [this](const std::string& a, const std::string& v) {
    const std::vector<double> x = parseNumbers(a, v, 3, 3);
    look_at = Eigen::Vector3d(x[0], x[1], x[2]);
    has_look_at = true;
  });
  parser.value("-azimuth", [this](const std::string& a, const std::string& v) {
    azimuth = parseDouble(a, v);
    orbit_given = true;
  });
  parser.value("-elevation", [this](const std::string& a, const std::string& v) {
    elevation = parseDouble(a, v);
    orbit_given = true;
    if (!(std::abs(elevation) <= 90.0)) throw UsageError("option -elevation: " + v + " must be in [-90, 90]");
  });
  parser.value("-fov", [this](const std::string& a, const std::string& v) {
    fov = parseDouble(a, v);
    fov_given = true;
    if (!(fov > 0.0 && fov < 180.0)) throw UsageError("option -fov: " + v + " must be in (0, 180)");
  });
}

void CameraSettings::printHelp() {
  print_info("    -width W         = image width in pixels (default: ");
  print_value("%d", kDefaultSize);
  print_info(")\n    -height H        = image height in pixels (default: ");
  print_value("%d", kDefaultSize);
  print_info(")\n    -view V          = orbit | sensor (default: sensor when the VIEWPOINT is not the identity,\n"
             "                       else orbit; sensor on an organized cloud fits the scan's intrinsics and\n"
             "                       renders its width x height unless -width / -height say otherwise; the\n"
             "                       orbit sees a scan from its sensor's side when the sensor origin lies\n"
             "                       outside the cloud's box and no -azimuth / -elevation / -from is given)\n");
  print_info("    -up AXIS         = x | y | z | -x | -y | -z, the world's up for the orbit and -from (default: ");
  print_value("y");
  print_info(",\n                       or -y with an identity VIEWPOINT for an organized cloud or a scan seen\n"
             "                       from its sensor's side: the sensor frame)\n");
  print_info("    -azimuth A       = orbit azimuth in degrees about the up axis (default: ");
  print_value("%g", kDefaultAzimuth);
  print_info(")\n    -elevation E     = orbit elevation in degrees above the plane normal to up (default: ");
  print_value("%g", kDefaultElevation);
  print_info(")\n    -from X,Y,Z      = camera position instead of the orbit (looks at the centre or -look_at)\n");
  print_info("    -look_at X,Y,Z   = point the camera looks at (with the orbit's distance when -from is not given)\n");
  print_info("    -fov F           = vertical field of view in degrees, 0 < F < 180 (default: ");
  print_value("%g", kDefaultFov);
  print_info(")\n");
}

Eigen::Vector3d CameraSettings::worldUp(bool sensor_frame, bool identity) const {
  if (up_axis >= 0) return PinholeCamera::axis(up_axis, up_sign);
  return sensor_frame && identity ? Eigen::Vector3d(0, -1, 0) : Eigen::Vector3d(0, 1, 0);
}

PinholeCamera CameraSettings::camera(const std::vector<Eigen::Vector3d>& grid, int grid_width, int grid_height,
                                     const std::vector<Eigen::Vector3d>& positions, const Eigen::Vector4f& origin,
                                     const Eigen::Quaternionf& orientation, std::string& described) const {
  const Eigen::Matrix3d R = orientation.normalized().toRotationMatrix().cast<double>();
  const Eigen::Vector3d t = origin.head<3>().cast<double>();
  const bool identity = R.isIdentity(1e-9) && t.norm() == 0.0;
  const bool organized = grid_height > 1;
  View v = view;
  if (v == View::Auto) v = identity || has_from || has_look_at ? View::Orbit : View::Sensor;
  if (v == View::Sensor) {
    PinholeCamera c;
    if (organized) {
      const bool fitted = PinholeCamera::sensor(grid, grid_width, grid_height, c);
      if (fitted && size_given) {  // the same view at another resolution
        const double sx = double(width) / grid_width, sy = double(height) / grid_height;
        c.fx *= sx, c.cx = (c.cx + 0.5) * sx - 0.5, c.fy *= sy, c.cy = (c.cy + 0.5) * sy - 0.5;
        c.width = width, c.height = height;
      }
      described = fitted ? "sensor pose, intrinsics fitted to the organized grid (fx " + shortNumber(c.fx) + ", fy " +
                               shortNumber(c.fy) + ")"
                         : "sensor pose (no intrinsics from the grid: too few points in front of the sensor)";
      if (!fitted && size_given) c.width = width, c.height = height;
    } else {
      PinholeCamera::sensor({}, width, height, c);
      c.tan_half_fov = std::tan(0.5 * fov * M_PI / 180.0);
      described = "sensor pose";
    }
    if (!fov_given || c.fx > 0) return c;
    c.tan_half_fov = std::tan(0.5 * fov * M_PI / 180.0);
    return c;
  }
  // Orbit (or -from / -look_at) in the world frame.
  Eigen::Vector3d lo = R * positions[0] + t, hi = lo;
  for (const Eigen::Vector3d& p : positions) {
    const Eigen::Vector3d w = R * p + t;
    lo = lo.cwiseMin(w), hi = hi.cwiseMax(w);
  }
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  const Eigen::Vector3d target = has_look_at ? look_at : centre;
  // A scan is seen from its sensor's side: with no -azimuth / -elevation / -from, and the
  // sensor origin (the VIEWPOINT translation; the origin for an identity pose) outside the
  // cloud's bounding box, the camera sits on the line from the target towards the sensor, at
  // the orbit's distance, upright in the sensor frame's convention for an identity pose (y
  // down, as pcl_viewer shows it). Models (the origin inside their box) keep the orbit.
  const Eigen::Vector3d margin = 0.05 * (hi - lo);
  const bool outside = ((t.array() < (lo - margin).array()) || (t.array() > (hi + margin).array())).any();
  const bool sensor_side = !has_from && !orbit_given && outside && (t - target).norm() > 0.0;
  const Eigen::Vector3d up = worldUp(organized || sensor_side, identity);
  double radius = 0.0;
  for (const Eigen::Vector3d& p : positions) radius = std::max(radius, (R * p + t - centre).norm());
  PinholeCamera w;
  if (has_from) {
    w = PinholeCamera::lookAt(from, target, up, width, height, fov);
    described = "from the given point";
  } else {
    w = PinholeCamera::orbit(target, radius, azimuth, elevation, width, height, fov, up);
    described = "orbit";
    if (sensor_side) {
      const double distance = (w.eye - target).norm();
      w = PinholeCamera::lookAt(target + distance * (t - target).normalized(), target, up, width, height, fov);
      described = "orbit from the sensor's side";
    }
  }
  const char* names[] = {"x", "y", "z"};
  int k = 0;
  for (int a = 0; a < 3; ++a)
    if (std::abs(up[a]) > 0.5) k = a;
  described += std::string(", up ") + (up[k] < 0 ? "-" : "+") + names[k];
  PinholeCamera c = w;
  c.eye = R.transpose() * (w.eye - t);
  c.forward = R.transpose() * w.forward;
  c.right = R.transpose() * w.right;
  c.up = R.transpose() * w.up;
  return c;
}

}  // namespace tools
}  // namespace pss
