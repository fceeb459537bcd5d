#include "support/samplers.h"

#include <cmath>

namespace pss {
namespace test {

double Rng::normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u, v, s;
  do {
    u = 2.0 * uniform() - 1.0;
    v = 2.0 * uniform() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double m = std::sqrt(-2.0 * std::log(s) / s);
  spare_ = v * m;
  has_spare_ = true;
  return u * m;
}

namespace {
pcl::PointNormal make(const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
  pcl::PointNormal q;
  q.x = static_cast<float>(p.x());
  q.y = static_cast<float>(p.y());
  q.z = static_cast<float>(p.z());
  q.normal_x = static_cast<float>(n.x());
  q.normal_y = static_cast<float>(n.y());
  q.normal_z = static_cast<float>(n.z());
  q.curvature = 0.0f;
  return q;
}
void finish(pcl::PointCloud<pcl::PointNormal>& c) {
  c.width = static_cast<std::uint32_t>(c.size());
  c.height = 1;
  c.is_dense = true;
}
}  // namespace

pcl::PointCloud<pcl::PointNormal> planeGrid(double x0, double x1, double y0, double y1, double s) {
  pcl::PointCloud<pcl::PointNormal> c;
  const int nx = static_cast<int>(std::floor((x1 - x0) / s + 1e-9)) + 1;
  const int ny = static_cast<int>(std::floor((y1 - y0) / s + 1e-9)) + 1;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      c.push_back(make(Eigen::Vector3d(x0 + i * s, y0 + j * s, 0.0), Eigen::Vector3d::UnitZ()));
  finish(c);
  return c;
}

pcl::PointCloud<pcl::PointNormal> sphere(std::size_t n, double R, double sigma, std::uint64_t seed,
                                         const Eigen::Vector3d& center) {
  Rng rng(seed);
  pcl::PointCloud<pcl::PointNormal> c;
  c.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double z = rng.uniform(-1.0, 1.0);
    const double phi = rng.uniform(0.0, 2.0 * M_PI);
    const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
    const Eigen::Vector3d nrm(rho * std::cos(phi), rho * std::sin(phi), z);
    const double e = sigma > 0 ? sigma * rng.normal() : 0.0;
    c.push_back(make(center + (R + e) * nrm, nrm));
  }
  finish(c);
  return c;
}

pcl::PointCloud<pcl::PointNormal> fibonacciSphere(std::size_t n, double R) {
  pcl::PointCloud<pcl::PointNormal> c;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / double(n);
    const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * double(i);
    const Eigen::Vector3d nrm(rho * std::cos(phi), rho * std::sin(phi), z);
    c.push_back(make(R * nrm, nrm));
  }
  finish(c);
  return c;
}

pcl::PointCloud<pcl::PointNormal> cylinder(std::size_t n, double R, double z0, double z1, double sigma,
                                           std::uint64_t seed) {
  Rng rng(seed);
  pcl::PointCloud<pcl::PointNormal> c;
  for (std::size_t i = 0; i < n; ++i) {
    const double phi = rng.uniform(0.0, 2.0 * M_PI);
    const double z = rng.uniform(z0, z1);
    const Eigen::Vector3d nrm(std::cos(phi), std::sin(phi), 0.0);
    const double e = sigma > 0 ? sigma * rng.normal() : 0.0;
    c.push_back(make((R + e) * nrm + Eigen::Vector3d(0, 0, z), nrm));
  }
  finish(c);
  return c;
}

pcl::PointCloud<pcl::PointNormal> cylinderRings(int rings, int per_ring, double R, double z0, double dz) {
  pcl::PointCloud<pcl::PointNormal> c;
  for (int k = 0; k < rings; ++k)
    for (int i = 0; i < per_ring; ++i) {
      const double phi = 2.0 * M_PI * (i + 0.5 * (k % 2)) / per_ring;
      const Eigen::Vector3d nrm(std::cos(phi), std::sin(phi), 0.0);
      c.push_back(make(R * nrm + Eigen::Vector3d(0, 0, z0 + k * dz), nrm));
    }
  finish(c);
  return c;
}

pcl::PointCloud<pcl::PointNormal> torus(std::size_t n, double R, double r, double sigma, std::uint64_t seed) {
  Rng rng(seed);
  pcl::PointCloud<pcl::PointNormal> c;
  c.reserve(n);
  while (c.size() < n) {
    // Area element (R + r cos v): rejection sampling on v keeps the density uniform.
    const double u = rng.uniform(0.0, 2.0 * M_PI);
    const double v = rng.uniform(0.0, 2.0 * M_PI);
    if (rng.uniform() * (R + r) > R + r * std::cos(v)) continue;
    const Eigen::Vector3d nrm(std::cos(v) * std::cos(u), std::cos(v) * std::sin(u), std::sin(v));
    const Eigen::Vector3d ring(R * std::cos(u), R * std::sin(u), 0.0);
    const double e = sigma > 0 ? sigma * rng.normal() : 0.0;
    c.push_back(make(ring + (r + e) * nrm, nrm));
  }
  finish(c);
  return c;
}

double sphereDistance(const Eigen::Vector3d& x, double R, const Eigen::Vector3d& c) {
  return std::abs((x - c).norm() - R);
}

double cylinderDistance(const Eigen::Vector3d& x, double R) { return std::abs(x.head<2>().norm() - R); }

double torusDistance(const Eigen::Vector3d& x, double R, double r) {
  const double q = x.head<2>().norm() - R;
  return std::abs(std::sqrt(q * q + x.z() * x.z()) - r);
}

pss::SurfaceSamples globalSamples(const pcl::PointCloud<pcl::PointNormal>& cloud, double h, bool normals) {
  pss::SurfaceSamples s;
  for (const auto& p : cloud) {
    s.positions.emplace_back(p.x, p.y, p.z);
    if (normals) s.normals.emplace_back(p.normal_x, p.normal_y, p.normal_z);
  }
  s.mode = pss::SupportMode::Global;
  s.radius = h;
  return s;
}

pcl::PointCloud<pcl::PointXYZ> positionsOnly(const pcl::PointCloud<pcl::PointNormal>& c) {
  pcl::PointCloud<pcl::PointXYZ> out;
  out.reserve(c.size());
  for (const auto& p : c) out.push_back(pcl::PointXYZ(p.x, p.y, p.z));
  out.width = static_cast<std::uint32_t>(out.size());
  out.height = 1;
  out.is_dense = c.is_dense;
  return out;
}

}  // namespace test
}  // namespace pss
