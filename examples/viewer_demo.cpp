// A PCL visualizer demo of PSS: a scan projected onto its point set surface, coloured by its
// exact mean curvature (2nd to 98th percentile), with normals. Keys are pcl_viewer's (h lists them).
//   viewer_demo scan.pcd [picture.png]   a window; with a PNG, draw once offscreen, save it and
//                                        exit (X is still needed: xvfb-run -a without a display)
#include <pss/surface/pss_projection.h>
#include <pcl/common/centroid.h>
#include <pcl/common/point_tests.h>
#include <pcl/io/pcd_io.h>
#include <pcl/visualization/pcl_visualizer.h>
#include <vtkRenderWindow.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) return std::fprintf(stderr, "usage: %s scan.pcd [picture.png]\n", argv[0]), 2;
  try {
    using Cloud = pcl::PointCloud<pcl::PointNormal>;
    pcl::PointCloud<pcl::PointXYZ>::Ptr scan(new pcl::PointCloud<pcl::PointXYZ>);
    if (pcl::io::loadPCDFile(argv[1], *scan) != 0) return std::fprintf(stderr, "error: cannot read %s\n", argv[1]), 1;
    // Onto the surface of per-point supports chosen from the data (the default), with exact normals;
    // NaN points of the scan are skipped as samples, and stay NaN.
    pss::PSSProjection<pcl::PointXYZ> projection;
    projection.setInputCloud(scan);
    Cloud projected;
    projection.process(projected);
    Cloud::Ptr surface(new Cloud);
    std::vector<float> k;  // |mean curvature| (its sign follows the normals, not oriented here)
    for (const auto& p : projected)  // points that failed numerically are NaN
      if (pcl::isFinite(p)) surface->push_back(p), k.push_back(surface->back().curvature = std::abs(p.curvature));
    if (surface->empty()) return std::fprintf(stderr, "error: no point of %s is on a surface\n", argv[1]), 1;
    std::sort(k.begin(), k.end());
    pcl::visualization::PCLVisualizer viewer("PSS viewer demo");
    if (argc == 3) viewer.getRenderWindow()->SetOffScreenRendering(1);  // a picture: draw offscreen
    viewer.setSize(640, 480), viewer.setShowFPS(false);
    pcl::visualization::PointCloudColorHandlerGenericField<pcl::PointNormal> curvature(surface, "curvature");
    viewer.addPointCloud<pcl::PointNormal>(surface, curvature, "surface");
    viewer.setPointCloudRenderingProperties(pcl::visualization::PCL_VISUALIZER_POINT_SIZE, 2, "surface");
    viewer.setPointCloudRenderingProperties(pcl::visualization::PCL_VISUALIZER_LUT,  // dark: flat, bright: curved
                                            pcl::visualization::PCL_VISUALIZER_LUT_VIRIDIS, "surface");
    viewer.setPointCloudRenderingProperties(pcl::visualization::PCL_VISUALIZER_LUT_RANGE, k[k.size() / 50],
                                            k[k.size() * 49 / 50], "surface");
    Eigen::Vector4f centre;
    pcl::compute3DCentroid(*surface, centre);
    const Eigen::Vector4f eye = scan->sensor_origin_;  // seen from the scanner, y down as a camera sees it
    const float distance = (centre - eye).head<3>().norm();
    viewer.addPointCloudNormals<pcl::PointNormal>(surface, 20, 0.01f * distance, "normals");
    viewer.setCameraPosition(eye.x(), eye.y(), eye.z(), centre.x(), centre.y(), centre.z(), 0.0, -1.0, 0.0);
    viewer.setCameraClipDistances(0.01 * distance, 10.0 * distance);
    if (argc == 2) return viewer.spin(), 0;  // interactive until the window closes
    viewer.spinOnce(), viewer.saveScreenshot(argv[2]);
    std::printf("viewer_demo: %zu of %zu points on the surface, picture %s\n", surface->size(), scan->size(), argv[2]);
    return 0;
  } catch (const std::exception& e) {
    return std::fprintf(stderr, "error: %s\n", e.what()), 1;
  }
}
