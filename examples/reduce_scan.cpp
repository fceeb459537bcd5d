// Reducing a dense scan to a few ellipsoidal supports, and looking at what is left:
//   pss::ProxyReduction -> save the ellipsoids -> ray-trace their surface into a PNG.
//
//   reduce_scan scan.{pcd,ply} proxies.pcd picture.png [keep_percent=5]
//
// 1. The variational proxy reduction (seed 8.3.2) partitions the scan into regions and fits
//    one ellipsoidal support to each (pss::PointEllipsoid: centre, normal, three axes).
// 2. The ellipsoids are an ordinary PCL cloud: pss::io::saveCloud writes them as a binary PCD
//    that pss_project, pss_mesh and pss_render read as they are.
// 3. Their point set surface is ray-traced (exact hits, shadow rays from one light) from a
//    camera that frames the reduced cloud, and shaded in grey.
#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>
#include <pss/io/image_io.h>
#include <pss/reduction/proxy_reduction.h>
#include <pss/surface/cloud_samples.h>
#include <pss/surface/pinhole_camera.h>
#include <pss/surface/ray_intersection.h>
#include <pss/surface/ray_tracing.h>

#include <pcl/common/common.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <exception>

int main(int argc, char** argv) {
  if (argc < 4 || argc > 5) {
    std::fprintf(stderr, "usage: %s scan.{pcd,ply} proxies.pcd picture.png [keep_percent=5]\n", argv[0]);
    return 2;
  }
  try {
    pcl::PointCloud<pcl::PointXYZ>::Ptr scan(new pcl::PointCloud<pcl::PointXYZ>);
    pss::io::loadCloud(argv[1], *scan);  // PCD or PLY; one clear error naming the problem
    const double keep = argc == 5 ? std::atof(argv[4]) : 5.0;

    // 1. Reduction to about keep % of the points.
    pss::ProxyReduction<pcl::PointXYZ> reduction;
    reduction.setInputCloud(scan);
    pss::ProxyReductionOptions o;
    o.target_count = std::max<int>(8, static_cast<int>(scan->size() * keep / 100.0));
    reduction.setOptions(o);
    pcl::PointCloud<pss::PointEllipsoid>::Ptr proxies(new pcl::PointCloud<pss::PointEllipsoid>);
    reduction.process(*proxies);

    // 2. The ellipsoids, as a cloud the other tools read.
    pss::io::saveCloud(argv[2], *proxies);

    // 3. Their surface, ray-traced with a shadow-casting light.
    pss::SampleExtraction extraction;
    const pss::SurfaceSamples samples = pss::samplesFromCloud(*proxies, nullptr, extraction);
    pss::PointSetSurface::ConstPtr surface(new pss::PointSetSurface(samples));
    pss::RayIntersection caster(surface);
    pss::RayTracingOptions to;
    to.lights = {{Eigen::Vector3d(1.0, 2.0, 3.0), 0.85}};
    to.shadows = true;
    pss::RayTracer tracer(caster, to);

    Eigen::Vector4f lo, hi;
    pcl::getMinMax3D(*proxies, lo, hi);
    const Eigen::Vector3d center = (0.5 * (lo + hi)).head<3>().cast<double>();
    const double radius = 0.5 * (hi - lo).head<3>().norm();
    // Stanford and most scan data are y-up: orbit about y, 20 degrees from the front, 15 above.
    const pss::PinholeCamera camera =
        pss::PinholeCamera::orbit(center, radius, 20.0, 15.0, 480, 360, 30.0, Eigen::Vector3d::UnitY());
    std::vector<pss::RayHit> hits;
    std::vector<pss::TracedShade> shades;
    tracer.trace(camera.rays(), hits, shades);

    pss::io::RgbImage image(camera.width, camera.height, 255, 255, 255);
    std::size_t hit_count = 0;
    for (int j = 0; j < camera.height; ++j)
      for (int i = 0; i < camera.width; ++i) {
        const std::size_t k = static_cast<std::size_t>(j) * camera.width + i;
        if (!hits[k].hit()) continue;
        ++hit_count;
        const auto g = static_cast<std::uint8_t>(std::clamp(255.0 * shades[k].light, 0.0, 255.0));
        std::uint8_t* p = image.pixel(i, j);
        p[0] = p[1] = p[2] = g;
      }
    pss::io::saveRgbPng(argv[3], image);

    std::printf("reduce_scan: %zu points -> %zu ellipsoids (%.1f %%), %zu of %d pixels on the surface\n",
                scan->size(), proxies->size(), 100.0 * double(proxies->size()) / double(scan->size()), hit_count,
                camera.width * camera.height);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
