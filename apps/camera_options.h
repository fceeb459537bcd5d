#pragma once
// The camera options shared by pss_render and pss_viewer (app layer only): -view, -up, -from,
// -look_at, -azimuth, -elevation, -fov, -width, -height, and the camera they pick for a cloud
// (an orbit that frames it upright, the scan's sensor pose, or -from looking at -look_at).
// Body: camera_options.cpp (library pss_tools).
#include "tool_support.h"

#include <pss/surface/pinhole_camera.h>

#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace pss {
namespace tools {

/** Comma-separated numbers, between \a lo and \a hi of them (a UsageError naming \a option otherwise). */
std::vector<double> parseNumbers(const std::string& option, const std::string& v, std::size_t lo, std::size_t hi);

/** The camera of a tool's command line. */
struct CameraSettings {
  enum class View { Auto, Orbit, Sensor };
  static constexpr int kDefaultSize = 512;
  static constexpr double kDefaultAzimuth = 30.0;
  static constexpr double kDefaultElevation = 20.0;
  static constexpr double kDefaultFov = 30.0;

  int width = kDefaultSize, height = kDefaultSize;
  bool size_given = false;
  double azimuth = kDefaultAzimuth, elevation = kDefaultElevation, fov = kDefaultFov;
  bool fov_given = false;
  bool orbit_given = false;  ///< -azimuth or -elevation was given
  View view = View::Auto;
  int up_axis = -1, up_sign = 1;  ///< -1: the default (y, or -y for an organized scan in its sensor frame)
  bool has_from = false, has_look_at = false;
  Eigen::Vector3d from = Eigen::Vector3d::Zero(), look_at = Eigen::Vector3d::Zero();

  /** Registers the options with \a parser. */
  void addTo(OptionParser& parser);
  /** Prints their help lines. */
  static void printHelp();

  /** The world's up vector of the orbit and -from (the default for a cloud seen in its
   *  \a sensor_frame, organized or viewed from its sensor's side, with an \a identity
   *  VIEWPOINT is -y, the sensor frame's up). */
  Eigen::Vector3d worldUp(bool sensor_frame, bool identity) const;

  /** \brief The camera, in the frame the points are stored in (pcl_viewer's reading of
   *  VIEWPOINT: world = R p + t, R from \a orientation, t from \a origin).
   *  \param grid  the stored points of an organized cloud, row-major grid_width x grid_height
   *               (empty otherwise), for the sensor intrinsics
   *  \param positions  the stored sample positions, for the orbit's bounding sphere
   *  \param described  set to a short description of the camera */
  PinholeCamera camera(const std::vector<Eigen::Vector3d>& grid, int grid_width, int grid_height,
                       const std::vector<Eigen::Vector3d>& positions, const Eigen::Vector4f& origin,
                       const Eigen::Quaternionf& orientation, std::string& described) const;
};


}  // namespace tools
}  // namespace pss
