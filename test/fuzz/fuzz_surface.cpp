// libFuzzer target: builds a point set surface from arbitrary bytes and projects onto it.
//
// Layout: byte 0 = flags (bits 0-1 kernel, 2-3 normal method, 4-5 operator, bit 6: per-point
// radii from the k-th neighbour through pss::PSSProjection instead of a global radius through
// pss::PointSetSurface, bit 7: off-center limit), byte 1 = k (3 + byte % 30) or the number of
// query points, bytes 2-5 = float radius (global) or radius scale (per-point), then floats:
// x y z per sample, or x y z nx ny nz when the normal method uses input normals. At most 400
// samples are used. pss::InvalidInputError is the expected outcome of bad input; a crash, a
// sanitizer report, another exception or a hang is a bug.
#include <pss/common/exceptions.h>
#include <pss/common/weight_kernels.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/pss_projection.h>
#include <pss/surface/surface_samples.h>

#include <pcl/console/print.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

namespace {

constexpr std::size_t kMaxSamples = 400;

float floatAt(const std::uint8_t* p) {
  float v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

pss::Kernel kernelOf(unsigned bits) {
  switch (bits & 3u) {
    case 1: return pss::Kernel::Wendland;
    case 2: return pss::Kernel::Gaussian;
    default: return pss::Kernel::Poly4;
  }
}

pss::NormalMethod normalsOf(unsigned bits) {
  switch (bits & 3u) {
    case 1: return pss::NormalMethod::Covariance;
    case 2: return pss::NormalMethod::InputNormals;
    case 3: return pss::NormalMethod::OrientedAverage;
    default: return pss::NormalMethod::Auto;
  }
}

pss::ProjectionOperator operatorOf(unsigned bits) {
  switch (bits & 3u) {
    case 1: return pss::ProjectionOperator::Simple;
    case 2: return pss::ProjectionOperator::Orthogonal;
    default: return pss::ProjectionOperator::AlmostOrthogonal;
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 6) return 0;
  const unsigned flags = data[0];
  const unsigned byte1 = data[1];
  const double scalar = floatAt(data + 2);
  const pss::NormalMethod normal_method = normalsOf(flags >> 2);
  const bool with_normals =
      normal_method == pss::NormalMethod::InputNormals || normal_method == pss::NormalMethod::OrientedAverage;
  const std::size_t stride = with_normals ? 6 : 3;
  const std::size_t n = std::min(kMaxSamples, (size - 6) / (4 * stride));

  pss::SurfaceOptions so;
  so.kernel = kernelOf(flags);
  so.normal_method = normal_method;
  so.off_center_limit = (flags & 0x80u) != 0;
  pss::ProjectionOptions po;
  po.method = operatorOf(flags >> 4);

  const std::uint8_t* p = data + 6;
  if ((flags & 0x40u) == 0) {
    // Global radius through the solver object, samples and queries in double.
    pss::SurfaceSamples samples;
    samples.mode = pss::SupportMode::Global;
    samples.radius = scalar;
    for (std::size_t i = 0; i < n; ++i, p += 4 * stride) {
      samples.positions.emplace_back(floatAt(p), floatAt(p + 4), floatAt(p + 8));
      if (with_normals) samples.normals.emplace_back(floatAt(p + 12), floatAt(p + 16), floatAt(p + 20));
    }
    try {
      const pss::PointSetSurface surface(samples, so);
      const std::size_t queries = std::min<std::size_t>(n, 1 + byte1 % 16);
      for (std::size_t i = 0; i < queries; ++i) {
        // A sample, and a point pushed off it by half a radius.
        const Eigen::Vector3d x = samples.positions[i];
        const Eigen::Vector3d y = x + Eigen::Vector3d(0.3, -0.2, 0.5) * samples.radius;
        (void)surface.project(x, po);
        (void)surface.evaluate(y, true);
        (void)surface.curvature(y);
        (void)surface.project(y, po);
      }
    } catch (const pss::InvalidInputError&) {
    }
    return 0;
  }

  // Per-point radii through the PCL adapter, single-threaded.
  try {
    pss::PSSProjectionOptions o;
    o.surface = so;
    o.bias_correction = so.bias_correction;  // as o.surface = so did before the field moved
    o.projection = po;
    o.support.radius_scale = scalar;
    o.threads = 1;
    pcl::PointCloud<pcl::PointNormal> out;
    const int k = 3 + static_cast<int>(byte1 % 30);
    if (with_normals) {
      pcl::PointCloud<pcl::PointNormal>::Ptr cloud(new pcl::PointCloud<pcl::PointNormal>);
      for (std::size_t i = 0; i < n; ++i, p += 24) {
        pcl::PointNormal q;
        q.x = floatAt(p), q.y = floatAt(p + 4), q.z = floatAt(p + 8);
        q.normal_x = floatAt(p + 12), q.normal_y = floatAt(p + 16), q.normal_z = floatAt(p + 20);
        q.curvature = 0.0f;
        cloud->push_back(q);
      }
      pss::PSSProjection<pcl::PointNormal> proj;
      proj.setInputCloud(cloud);
      proj.setKSearch(k);
      proj.setOptions(o);
      proj.process(out);
    } else {
      pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
      for (std::size_t i = 0; i < n; ++i, p += 12) cloud->push_back(pcl::PointXYZ(floatAt(p), floatAt(p + 4), floatAt(p + 8)));
      pss::PSSProjection<pcl::PointXYZ> proj;
      proj.setInputCloud(cloud);
      proj.setKSearch(k);
      proj.setOptions(o);
      proj.process(out);
    }
  } catch (const pss::InvalidInputError&) {
  }
  return 0;
}
