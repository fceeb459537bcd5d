// Scan cleaning with PCL and PSS, in the order a pipeline would run it:
//   pcl::StatisticalOutlierRemoval -> pss::PSSProjection -> pss::PSSReconstruction -> save.
//
//   scan_cleaning scan.pcd cleaned.pcd mesh.ply
//
// 1. Outliers (isolated points a scanner leaves in the air) go first: PSS would otherwise
//    build a small surface around each of them.
// 2. The projection moves every remaining point onto the point set surface of the cloud
//    (Adamson and Alexa), with per-point supports from the 16th neighbour: the noise is
//    smoothed out, and each point gets its exact normal and mean curvature.
// 3. The reconstruction meshes the same surface by marching cubes; with the cleaned points
//    as input, the mesh has oriented normals without a separate estimation step.
#include <pss/surface/pss_projection.h>
#include <pss/surface/pss_reconstruction.h>

#include <pcl/common/point_tests.h>
#include <pcl/filters/filter.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s scan.pcd cleaned.pcd mesh.ply\n", argv[0]);
    return 2;
  }
  try {
    pcl::PointCloud<pcl::PointXYZ>::Ptr scan(new pcl::PointCloud<pcl::PointXYZ>);
    if (pcl::io::loadPCDFile(argv[1], *scan) != 0) {
      std::fprintf(stderr, "error: cannot read %s\n", argv[1]);
      return 1;
    }
    pcl::Indices finite;
    pcl::removeNaNFromPointCloud(*scan, *scan, finite);

    // 1. Statistical outlier removal (PCL): mean distance to 16 neighbours within 2 sigma.
    pcl::PointCloud<pcl::PointXYZ>::Ptr kept(new pcl::PointCloud<pcl::PointXYZ>);
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(scan);
    sor.setMeanK(16);
    sor.setStddevMulThresh(2.0);
    sor.filter(*kept);

    // 2. Projection onto the point set surface (PSS), per-point radii from the 16th neighbour.
    pss::PSSProjection<pcl::PointXYZ> proj;
    proj.setInputCloud(kept);
    proj.setKSearch(16);
    pcl::PointCloud<pcl::PointNormal>::Ptr cleaned(new pcl::PointCloud<pcl::PointNormal>);
    proj.process(*cleaned);  // x y z, exact normals; failed points are NaN (is_dense = false)
    pcl::PointCloud<pcl::PointNormal>::Ptr valid(new pcl::PointCloud<pcl::PointNormal>);
    for (const auto& p : *cleaned)
      if (pcl::isFinite(p)) valid->push_back(p);
    pcl::io::savePCDFileBinary(argv[2], *valid);

    // 3. A mesh of the surface of the cleaned points (oriented by the projection's normals).
    pss::PSSReconstruction<pcl::PointNormal> mesher;
    mesher.setInputCloud(valid);
    mesher.setKSearch(16);
    pss::PSSReconstructionOptions o;
    o.orient_normals = true;  // the projection's normals are exact but not consistently oriented
    mesher.setOptions(o);
    pcl::PolygonMesh mesh;
    mesher.reconstruct(mesh);
    pcl::io::savePLYFileBinary(argv[3], mesh);

    std::printf("scan_cleaning: %zu points, %zu after outlier removal, %zu on the surface, mesh of %zu triangles\n",
                scan->size(), kept->size(), valid->size(), mesh.polygons.size());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
