#pragma once
#include <pss/surface/pss_reconstruction.h>

#include <pss/common/exceptions.h>
#include <pss/surface/scale_selection.h>
#include <pss/surface/support_setup.h>

#include <pcl/PCLPointField.h>
#include <pcl/console/print.h>
#include <pcl/type_traits.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

namespace pss {

template <typename PointNT>
IndexedMesh PSSReconstruction<PointNT>::buildMesh() {
  const char* fn = "PSSReconstruction::reconstruct";
  const PSSReconstructionOptions& o = options_;
  if (o.surface.normal_method == NormalMethod::Covariance)
    throw InvalidInputError(std::string(fn) + ": normal_method covariance has no consistent sign; use auto, normals or oriented");
  if (o.grid_resolution < 0)
    throw InvalidInputError(std::string(fn) + ": grid_resolution = " + std::to_string(o.grid_resolution) + " must not be negative");
  if (o.mesh.cell_size < 0.0 || !std::isfinite(o.mesh.cell_size))
    throw InvalidInputError(std::string(fn) + ": cell_size = " + std::to_string(o.mesh.cell_size) + " must not be negative");
  if (!(o.cell_scale > 0.0) || !std::isfinite(o.cell_scale))
    throw InvalidInputError(std::string(fn) + ": cell_scale = " + std::to_string(o.cell_scale) + " must be positive");

  SupportSetup setup = this->supportSetup(o.support, o.threads, fn);
  setup.options.scale.kernel = o.surface.kernel;
  setup.min_samples = 4;
  setup.relative_coordinates = true;  // as this adapter has always searched (see SupportSetup)
  SampleExtraction ex;
  SurfaceSamples samples = setupSupports(*input_, fake_indices_ ? nullptr : indices_.get(), setup, ex);
  skipped_ = ex.skipped;
  // Signed f needs oriented normals: estimate and orient them when the input has none.
  normals_estimated_ = false;
  orientation_ = OrientNormalsResult();
  OrientNormalsOptions orientation = o.orientation;
  orientation.threads = o.threads;
  if (!samples.hasNormals()) {
    if (o.surface.normal_method == NormalMethod::InputNormals || o.surface.normal_method == NormalMethod::OrientedAverage)
      PCL_DEBUG("[pss::PSSReconstruction] the input has no usable normals; estimating them\n");
    if (static_cast<int>(samples.positions.size()) <= o.normal_k || o.normal_k < 2)
      throw InvalidInputError(std::string(fn) + ": normal_k = " + std::to_string(o.normal_k) +
                              " must be at least 2 and below the number of points (" +
                              std::to_string(samples.positions.size()) + ")");
    samples.normals = estimateNormals(samples.positions, o.normal_k, o.threads);
    orientation_ = orientNormals(samples.positions, samples.normals, orientation);
    // Degenerate neighbourhoods gave zero normals; the surface needs unit ones everywhere.
    for (auto& n : samples.normals)
      if (!(n.squaredNorm() > 0.0)) n = Eigen::Vector3d::UnitZ();
    normals_estimated_ = true;
  } else if (o.orient_normals) {
    orientation_ = orientNormals(samples.positions, samples.normals, orientation);
  }

  SurfaceOptions so = o.surface;
  so.threads = o.threads;
  so.bias_correction = o.bias_correction && o.mesh.iso_level == 0.0;
  auto surface = std::make_shared<PointSetSurface>(samples, so);
  surface_ = surface;

  int spacing_band = 0;
  if (o.mesh.cell_size > 0.0) {
    cell_size_ = o.mesh.cell_size;
  } else if (o.grid_resolution > 0) {
    Eigen::Vector3d lo = samples.positions.front(), hi = lo;
    for (const auto& p : samples.positions) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    cell_size_ = (hi - lo).maxCoeff() / o.grid_resolution;
  } else if (samples.mode == SupportMode::Ellipsoid) {
    // A cell crossing the surface has corners up to sqrt(3) cells off it; along the normal a
    // flat ellipsoid reaches only its smallest half-axis, so that is the radius to scale.
    std::vector<double> smallest(samples.inverse_transforms.size());
    for (std::size_t i = 0; i < smallest.size(); ++i)
      smallest[i] = 1.0 / samples.inverse_transforms[i].rowwise().norm().maxCoeff();
    std::nth_element(smallest.begin(), smallest.begin() + smallest.size() / 2, smallest.end());
    cell_size_ = 0.5 * o.cell_scale * smallest[smallest.size() / 2];
  } else {
    cell_size_ = o.cell_scale * medianSampleSpacing(samples.positions, o.threads);
    if (!(cell_size_ > 0.0)) cell_size_ = 0.5 * o.cell_scale * surface->typicalRadius();  // coincident samples
    else spacing_band = static_cast<int>(std::ceil(2.0 / o.cell_scale - 1e-9));
  }
  MarchingCubesOptions mc = o.mesh;
  // Cells from the spacing: the band reaches two spacings from every sample, the largest gaps
  // of a random sampling (band 1 at one spacing left holes in a noisy sphere).
  if (mc.band >= 0 && mc.band <= 8) mc.band = std::min(8, std::max(mc.band, spacing_band));  // else refused below
  if (so.bias_correction) mc.project_vertices = true;
  mc.cell_size = cell_size_;
  mc.threads = o.threads;
  stats_ = MarchingCubesStats();
  IndexedMesh mesh = meshPointSetSurface(*surface, samples.positions, mc, &stats_);
  if (stats_.projection_failures > 0)
    PCL_DEBUG("[pss::PSSReconstruction] %zu of %zu vertices failed to project\n", stats_.projection_failures,
              mesh.vertices.size());
  return mesh;
}

template <typename PointNT>
void PSSReconstruction<PointNT>::performReconstruction(pcl::PolygonMesh& output) {
  const IndexedMesh mesh = buildMesh();
  pcl::PCLPointCloud2& cloud = output.cloud;
  cloud = pcl::PCLPointCloud2();
  cloud.header = input_->header;
  const char* names[] = {"x", "y", "z", "normal_x", "normal_y", "normal_z"};
  for (int f = 0; f < 6; ++f) {
    pcl::PCLPointField field;
    field.name = names[f];
    field.offset = static_cast<std::uint32_t>(4 * f);
    field.datatype = pcl::PCLPointField::FLOAT32;
    field.count = 1;
    cloud.fields.push_back(field);
  }
  cloud.point_step = 24;
  cloud.width = static_cast<std::uint32_t>(mesh.vertices.size());
  cloud.height = 1;
  cloud.row_step = cloud.point_step * cloud.width;
  cloud.is_bigendian = false;
  cloud.data.resize(static_cast<std::size_t>(cloud.row_step));
  bool dense = true;
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const float v[6] = {float(mesh.vertices[i].x()), float(mesh.vertices[i].y()), float(mesh.vertices[i].z()),
                        float(mesh.normals[i].x()),  float(mesh.normals[i].y()),  float(mesh.normals[i].z())};
    dense = dense && std::isfinite(v[3]);
    std::memcpy(&cloud.data[i * 24], v, sizeof(v));
  }
  cloud.is_dense = dense;
  output.polygons.resize(mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    auto& v = output.polygons[t].vertices;
    v.resize(3);
    for (int c = 0; c < 3; ++c) v[c] = static_cast<pcl::index_t>(mesh.triangles[t][c]);
  }
}

template <typename PointNT>
void PSSReconstruction<PointNT>::performReconstruction(pcl::PointCloud<PointNT>& points,
                                                       std::vector<pcl::Vertices>& polygons) {
  const IndexedMesh mesh = buildMesh();
  points.clear();
  points.resize(mesh.vertices.size());
  points.header = input_->header;
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    PointNT& p = points[i];
    p.x = float(mesh.vertices[i].x());
    p.y = float(mesh.vertices[i].y());
    p.z = float(mesh.vertices[i].z());
    if constexpr (pcl::traits::has_normal<PointNT>::value) {
      p.normal_x = float(mesh.normals[i].x());
      p.normal_y = float(mesh.normals[i].y());
      p.normal_z = float(mesh.normals[i].z());
    }
  }
  polygons.resize(mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    polygons[t].vertices.resize(3);
    for (int c = 0; c < 3; ++c) polygons[t].vertices[c] = static_cast<pcl::index_t>(mesh.triangles[t][c]);
  }
}

}  // namespace pss
