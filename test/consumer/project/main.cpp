// A downstream program: projects four points onto the surface of a bundled sphere scan using
// the installed pss package only.
#include <pss/io/cloud_io.h>
#include <pss/surface/pss_projection.h>

#include <pcl/point_types.h>

#include <cmath>
#include <cstdio>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: app cloud.{pcd,ply}\n");
    return 2;
  }
  try {
    pcl::PointCloud<pcl::PointNormal>::Ptr cloud(new pcl::PointCloud<pcl::PointNormal>);
    pss::io::loadCloud(argv[1], *cloud);

    pcl::PointCloud<pcl::PointXYZ>::Ptr query(new pcl::PointCloud<pcl::PointXYZ>);
    query->push_back(pcl::PointXYZ(1.1f, 0.0f, 0.0f));
    query->push_back(pcl::PointXYZ(0.0f, 0.9f, 0.0f));
    query->push_back(pcl::PointXYZ(0.0f, 0.0f, -1.05f));
    query->push_back(pcl::PointXYZ(0.6f, 0.6f, 0.6f));

    pss::PSSProjection<pcl::PointNormal> proj;
    proj.setInputCloud(cloud);
    proj.setKSearch(16);
    proj.setQueryPoints(query);
    pcl::PointCloud<pcl::PointNormal> out;
    proj.process(out);

    int ok = 0;
    for (const auto& p : out) {
      const float r = std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
      if (std::isfinite(r) && std::abs(r - 1.0f) < 0.03f) ++ok;
    }
    std::printf("projected %d of %zu query points onto the sphere\n", ok, out.size());
    return ok == static_cast<int>(out.size()) ? 0 : 1;
  } catch (const pcl::PCLException& e) {
    std::fprintf(stderr, "app: %s\n", e.what());
    return 1;
  }
}
