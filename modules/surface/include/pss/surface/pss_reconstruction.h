#pragma once
/** \file pss_reconstruction.h
 *  \brief PCL adapter: a welded triangle mesh of the point set surface by sparse marching cubes
 *  (math.md section 11), on pcl::SurfaceReconstruction like pcl::MarchingCubesHoppe.
 *
 *  \code
 *  pss::PSSReconstruction<pcl::PointNormal> mesher;
 *  mesher.setInputCloud(cloud);            // oriented normals, or none (then estimated + oriented)
 *  mesher.setSearchRadius(0.05);           // or setKSearch(16) for per-point radii
 *  pss::PSSReconstructionOptions o;
 *  o.grid_resolution = 128;                // cell = longest bounding-box side / 128 (or o.mesh.cell_size)
 *  mesher.setOptions(o);
 *  pcl::PolygonMesh mesh;
 *  mesher.reconstruct(mesh);               // indexed, x y z normal_x normal_y normal_z
 *  \endcode
 *
 *  Normals: marching cubes needs f with a consistent sign. Inputs with normals must have them
 *  oriented (or set orient_normals to orient them with pss::orientNormals first). Inputs
 *  without usable normals (pcl::PointXYZ, or any NaN / zero normal) get PCA normals from
 *  normal_k neighbours, oriented by pss::orientNormals; getNormalsEstimated() tells. The
 *  covariance normal variant (unsigned) is refused. The output cloud holds x y z and the exact
 *  outward normal -grad f / |grad f| of every vertex (float32, packed); polygons are triangles,
 *  counter-clockwise seen from outside. The mesh is open where the surface's domain or the
 *  off-center limit ends. Results do not depend on the thread count. */
#include <pss/common/point_types.h>
#include <pss/surface/marching_cubes.h>
#include <pss/surface/orient_normals.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/support_setup.h>

#include <pcl/PolygonMesh.h>
#include <pcl/Vertices.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/search.h>
#include <pcl/surface/reconstruction.h>

#include <memory>
#include <string>
#include <vector>

namespace pss {

/** \brief Options of PSSReconstruction beyond PCL's standard knobs. The cell edge is
 *  mesh.cell_size when positive, else the longest side of the samples' bounding box /
 *  grid_resolution when that is positive, else cell_scale x the median sample spacing. */
struct PSSReconstructionOptions {
  SurfaceOptions surface;      ///< the surface definition; normal_method must be signed (not Covariance); its threads is set from threads
  MarchingCubesOptions mesh;   ///< iso_level, band, project_vertices (+ projection), max_cells, and cell_size (> 0: the cell edge, takes precedence); its threads is set from threads
  int grid_resolution = 0;     ///< > 0 (and no mesh.cell_size): cell = longest side of the samples' bounding box / grid_resolution
  /** Neither given: cell = cell_scale x the median sample spacing d_8 sqrt(pi / 8) (the
   *  distance to the 8th neighbour of a uniform sampling of unit density is sqrt(8 / pi)), so
   *  that the mesh resolution follows the samples, not the support (math.md section 11
   *  [recon]); ellipsoids: cell_scale x half the median smallest half-axis. With cells from
   *  the spacing, mesh.band is raised to ceil(2 / cell_scale): the band reaches two spacings
   *  from every sample, the largest gaps of a random sampling. */
  double cell_scale = 1.0;
  /** Mesh the bias-corrected surface (math.md section 2b): every vertex is projected onto it,
   *  as PSSProjection projects points (at iso_level 0 only). false: the plain f = 0, vertices
   *  where mesh.project_vertices puts them. Replaces surface.bias_correction. */
  bool bias_correction = true;
  SupportOptions support;      ///< radius_scale of setKSearch; own supports of pss::PointRadius / pss::PointEllipsoid inputs
  bool orient_normals = false;     ///< orient the input's own normals with pss::orientNormals first
  int normal_k = 16;               ///< neighbours of the PCA normals estimated for inputs without normals
  OrientNormalsOptions orientation;  ///< how estimated (or orient_normals) normals are oriented; its threads is set from threads
  int threads = 0;             ///< OpenMP threads of every stage (radii, normals, orientation, surface, marching cubes), 0 = all (OMP_NUM_THREADS honoured)
};

template <typename PointNT>
class PSSReconstruction : public pcl::SurfaceReconstruction<PointNT>, public SupportParameters {
public:
  using Ptr = std::shared_ptr<PSSReconstruction<PointNT>>;
  using ConstPtr = std::shared_ptr<const PSSReconstruction<PointNT>>;
  using SearchPtr = typename pcl::search::Search<PointNT>::Ptr;

  /** The kd-tree of pcl::SurfaceReconstruction is not needed (the surface has its own index). */
  PSSReconstruction() { this->check_tree_ = false; }
  ~PSSReconstruction() override = default;

  void setOptions(const PSSReconstructionOptions& options) { options_ = options; }
  const PSSReconstructionOptions& getOptions() const { return options_; }

  /** \brief The surface built by the last reconstruct() call. */
  std::shared_ptr<const PointSetSurface> getSurface() const { return surface_; }
  /** \brief Cell size used by the last call. */
  double getCellSize() const { return cell_size_; }
  /** \brief Counts of the last call (cells, corners, skipped cells, projection failures). */
  const MarchingCubesStats& getStats() const { return stats_; }
  /** \brief Whether the last call estimated (and oriented) normals itself. */
  bool getNormalsEstimated() const { return normals_estimated_; }
  /** \brief What the orientation of the last call did (zero when none ran). */
  const OrientNormalsResult& getOrientation() const { return orientation_; }
  /** \brief Input points skipped as samples (non-finite coordinates or supports). */
  std::size_t getSkippedInputCount() const { return skipped_; }

protected:
  std::string getClassName() const override { return "PSSReconstruction"; }
  void performReconstruction(pcl::PolygonMesh& output) override;
  void performReconstruction(pcl::PointCloud<PointNT>& points, std::vector<pcl::Vertices>& polygons) override;

private:
  IndexedMesh buildMesh();

  PSSReconstructionOptions options_;
  std::shared_ptr<const PointSetSurface> surface_;
  double cell_size_ = 0.0;
  MarchingCubesStats stats_;
  bool normals_estimated_ = false;
  OrientNormalsResult orientation_;
  std::size_t skipped_ = 0;

  using pcl::PCLBase<PointNT>::input_;
  using pcl::PCLBase<PointNT>::indices_;
  using pcl::PCLBase<PointNT>::fake_indices_;
};

}  // namespace pss

#ifdef PSS_NO_PRECOMPILE
#include <pss/surface/impl/pss_reconstruction.hpp>
#else
// Instantiated in the library (pcl_surface and pcl_search have no bodies for these types).
extern template class pcl::SurfaceReconstruction<pss::PointRadius>;
extern template class pcl::SurfaceReconstruction<pss::PointEllipsoid>;
#endif
