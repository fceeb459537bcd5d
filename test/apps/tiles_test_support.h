#pragma once
// Shared by the pss_tiles tool tests: the synthetic terrain they tile and a run of pss_tiles on
// one or more ranks.
#include "tool_test_support.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <random>
#include <string>

namespace pss {
namespace test {

/** A terrain with a building (a flat roof 8 m up over [bx0, bx1] x [by0, by1] of the grid),
 *  organized \a width x \a height on a jittered 1 m grid off the origin (x from 1000, y from
 *  2000), with its analytic normals, 2 cm noise and NaN points at \a nan_points. */
inline pcl::PointCloud<pcl::PointNormal> syntheticTerrain(int width, int height, unsigned seed,
                                                          std::initializer_list<int> nan_points, double bx0 = 20,
                                                          double bx1 = 35, double by0 = 15, double by1 = 30) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  std::normal_distribution<double> noise(0.0, 0.02);
  pcl::PointCloud<pcl::PointNormal> t(width, height);
  for (int j = 0; j < height; ++j)
    for (int i = 0; i < width; ++i) {
      const double x = i + jitter(rng), y = j + jitter(rng);
      double z = 2.0 * std::sin(x / 7.0) * std::cos(y / 5.0);
      Eigen::Vector3d n(-2.0 / 7.0 * std::cos(x / 7.0) * std::cos(y / 5.0), 2.0 / 5.0 * std::sin(x / 7.0) * std::sin(y / 5.0),
                        1.0);
      if (x > bx0 && x < bx1 && y > by0 && y < by1) z = 8.0, n = Eigen::Vector3d(0, 0, 1);
      n.normalize();
      pcl::PointNormal& p = t.at(i, j);
      p.x = static_cast<float>(1000.0 + x);
      p.y = static_cast<float>(2000.0 + y);
      p.z = static_cast<float>(z + noise(rng));
      p.normal_x = static_cast<float>(n.x()), p.normal_y = static_cast<float>(n.y()), p.normal_z = static_cast<float>(n.z());
      p.curvature = 0.f;
    }
  for (int k : nan_points) t[k].x = t[k].y = t[k].z = std::numeric_limits<float>::quiet_NaN();
  t.is_dense = false;
  return t;
}

/** Runs `tiles args` in \a cwd, on \a ranks ranks under `mpirun --allow-run-as-root
 *  --oversubscribe` (1: without mpirun), with \a env before the command; its output files go to
 *  \a out. Under mpirun, OpenMPI loads and unloads its plugins (dlopen), and LeakSanitizer
 *  reports their allocations at exit against unknown or unrelated modules, so the sanitizer
 *  pass checks leaks only in the runs without mpirun (ASAN_OPTIONS is ignored elsewhere).
 *  Afterwards the temporary tile directory must be gone, whatever happened. */
inline ToolResult runTiles(const std::string& tiles, const std::string& mpirun, const std::filesystem::path& cwd,
                           const std::filesystem::path& out, const std::string& args, int ranks, const std::string& env = "") {
  const std::string mpi_env = env + " ASAN_OPTIONS=\"${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0\"";
  const ToolResult r =
      ranks == 1 ? runTool(tiles, cwd, out, PSS_DATA_DIR, args, env)
                 : runTool(mpirun, cwd, out, PSS_DATA_DIR,
                           "--allow-run-as-root --oversubscribe -np " + std::to_string(ranks) + " '" + tiles + "' " + args,
                           mpi_env);
  for (const auto& e : std::filesystem::directory_iterator(out))
    EXPECT_EQ(e.path().filename().string().find(".pss_tiles."), std::string::npos) << e.path();
  return r;
}

}  // namespace test
}  // namespace pss
