#pragma once
/** \file samplers.h
 *  \brief Seeded samplers of analytic surfaces (plane, sphere, cylinder, torus) with exact
 *  normals and optional Gaussian noise along the normal, plus their exact distance functions.
 *  Deterministic: the same seed gives the same points on every machine (std::mt19937_64 and
 *  our own normal transform, not std::normal_distribution, whose output is unspecified). */
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <pss/surface/surface_samples.h>

#include <Eigen/Core>

#include <cstdint>
#include <random>
#include <vector>

namespace pss {
namespace test {

/** \brief Portable seeded generator: uniform [0,1) and standard normal (Box-Muller). */
class Rng {
public:
  explicit Rng(std::uint64_t seed) : gen_(seed) {}
  double uniform() { return (gen_() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  double normal();

private:
  std::mt19937_64 gen_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

/** \brief Regular grid on the plane z = 0 over [x0, x1] x [y0, y1] with spacing s, normals +z. */
pcl::PointCloud<pcl::PointNormal> planeGrid(double x0, double x1, double y0, double y1, double s);

/** \brief n uniform random points on the sphere of radius R about c, outward normals,
 *  Gaussian noise sigma along the normal. */
pcl::PointCloud<pcl::PointNormal> sphere(std::size_t n, double R, double sigma, std::uint64_t seed,
                                         const Eigen::Vector3d& c = Eigen::Vector3d::Zero());

/** \brief Near-uniform deterministic sphere sampling (Fibonacci spiral), outward normals. */
pcl::PointCloud<pcl::PointNormal> fibonacciSphere(std::size_t n, double R);

/** \brief Cylinder of radius R around the z axis, z in [z0, z1]: n uniform random points. */
pcl::PointCloud<pcl::PointNormal> cylinder(std::size_t n, double R, double z0, double z1, double sigma,
                                           std::uint64_t seed);

/** \brief Cylinder as rings: `rings` rings at z = z0 + k*dz, `per_ring` points each. */
pcl::PointCloud<pcl::PointNormal> cylinderRings(int rings, int per_ring, double R, double z0, double dz);

/** \brief Torus around the z axis, major radius R, minor r: n points uniform by area. */
pcl::PointCloud<pcl::PointNormal> torus(std::size_t n, double R, double r, double sigma, std::uint64_t seed);

/** \brief Exact distance functions (unsigned). */
double sphereDistance(const Eigen::Vector3d& x, double R, const Eigen::Vector3d& c = Eigen::Vector3d::Zero());
double cylinderDistance(const Eigen::Vector3d& x, double R);
double torusDistance(const Eigen::Vector3d& x, double R, double r);

/** \brief Drops the normals. */
pcl::PointCloud<pcl::PointXYZ> positionsOnly(const pcl::PointCloud<pcl::PointNormal>& c);

/** Samples of \a cloud with the global support radius \a h (eq. 8.1), with its normals when \a normals. */
pss::SurfaceSamples globalSamples(const pcl::PointCloud<pcl::PointNormal>& cloud, double h, bool normals = true);

}  // namespace test
}  // namespace pss
