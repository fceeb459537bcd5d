#pragma once
/** \file pss_projection.h
 *  \brief PCL adapter: project a cloud (or separate query points) onto its point set surface.
 *
 *  Used like pcl::MovingLeastSquares:
 *  \code
 *  pss::PSSProjection<pcl::PointXYZ> proj;
 *  proj.setInputCloud(cloud);
 *  proj.setSearchRadius(0.05);          // or proj.setKSearch(16) for per-point radii
 *  pcl::PointCloud<pcl::PointNormal> out;
 *  proj.process(out);                   // points on the surface, exact normals, mean curvature
 *  \endcode
 *  Output: one pcl::PointNormal per query point, in query order (organized inputs stay
 *  organized); `curvature` holds the mean curvature (k1 + k2) / 2 (positive where the
 *  surface bends away from the normal). A point that fails is NaN and is_dense is false;
 *  getStatus() tells why. Results do not depend on the thread count. */
#include <pss/surface/point_set_surface.h>
#include <pss/surface/support_setup.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/search.h>
#include <pcl/surface/processing.h>

#include <atomic>
#include <limits>
#include <memory>
#include <vector>

namespace pss {

namespace detail {

/** \brief One projection result as PSSProjection writes it: the point, exact normal and mean
 *  curvature in \a o, the principal curvatures in \a pc (NaN where the point failed, and the
 *  curvature fields NaN without \a compute_curvature). Shared with the tiled projection
 *  (pss::tiles), whose output must be the same bytes. */
inline void storeProjection(const ProjectionResult& r, bool compute_curvature, pcl::PointNormal& o,
                            pcl::PrincipalCurvatures& pc) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  if (!r.ok()) {
    o.x = o.y = o.z = nan;
    o.normal_x = o.normal_y = o.normal_z = nan;
    o.curvature = nan;
    pc.principal_curvature_x = pc.principal_curvature_y = pc.principal_curvature_z = nan;
    pc.pc1 = pc.pc2 = nan;
    return;
  }
  o.x = static_cast<float>(r.point.x());
  o.y = static_cast<float>(r.point.y());
  o.z = static_cast<float>(r.point.z());
  o.normal_x = static_cast<float>(r.normal.x());
  o.normal_y = static_cast<float>(r.normal.y());
  o.normal_z = static_cast<float>(r.normal.z());
  if (compute_curvature) {
    o.curvature = static_cast<float>(r.meanCurvature());
    pc.principal_curvature_x = static_cast<float>(r.direction1.x());
    pc.principal_curvature_y = static_cast<float>(r.direction1.y());
    pc.principal_curvature_z = static_cast<float>(r.direction1.z());
    pc.pc1 = static_cast<float>(r.k1);
    pc.pc2 = static_cast<float>(r.k2);
  } else {
    o.curvature = nan;
    pc.principal_curvature_x = pc.principal_curvature_y = pc.principal_curvature_z = nan;
    pc.pc1 = pc.pc2 = nan;
  }
}

}  // namespace detail

/** \brief Options of PSSProjection beyond PCL's standard knobs. Every default is the one
 *  written here; the nested structs keep their own defaults. */
struct PSSProjectionOptions {
  SurfaceOptions surface;        ///< the surface definition (kernel, normals, off-center limit); its bias_correction and threads are set from the fields below
  ProjectionOptions projection;  ///< operator, tolerance, iterations, normal/curvature output
  SupportOptions support;        ///< radius_scale of setKSearch; own supports of pss::PointRadius / pss::PointEllipsoid inputs
  /** Correct the smoothing bias (SurfaceOptions::bias_correction, math.md section 2): scan
   *  cleaning wants points on the sampled surface, so it is on here. false gives points on
   *  the plain point set surface f = 0. Replaces surface.bias_correction. */
  bool bias_correction = true;
  int threads = 0;               ///< OpenMP threads of the kNN radii, the surface construction and the projection, 0 = all (OMP_NUM_THREADS honoured); replaces surface.threads
};

template <typename PointInT>
class PSSProjection : public pcl::CloudSurfaceProcessing<PointInT, pcl::PointNormal>, public SupportParameters {
public:
  using Ptr = std::shared_ptr<PSSProjection<PointInT>>;
  using ConstPtr = std::shared_ptr<const PSSProjection<PointInT>>;
  using PointCloudIn = pcl::PointCloud<PointInT>;
  using PointCloudOut = pcl::PointCloud<pcl::PointNormal>;
  using SearchPtr = typename pcl::search::Search<PointInT>::Ptr;
  using QueryCloud = pcl::PointCloud<pcl::PointXYZ>;

  PSSProjection() = default;
  ~PSSProjection() override = default;

  /** \brief Search used for the k-nearest-neighbour radii (a KdTree when none is set). */
  void setSearchMethod(const SearchPtr& search) { search_ = search; }
  SearchPtr getSearchMethod() const { return search_; }

  /** \brief Project these points instead of the input's own (null: the input's). */
  void setQueryPoints(const typename QueryCloud::ConstPtr& query) { query_ = query; }

  void setOptions(const PSSProjectionOptions& options) { options_ = options; }
  const PSSProjectionOptions& getOptions() const { return options_; }

  /** \brief The surface built by the last process() call. */
  std::shared_ptr<const PointSetSurface> getSurface() const { return surface_; }
  /** \brief Status of every output point of the last process() call. */
  const std::vector<PointStatus>& getStatus() const { return status_; }
  /** \brief Iterations of every output point. */
  const std::vector<int>& getIterations() const { return iterations_; }
  /** \brief Principal curvatures (pc1 >= pc2) and the direction of pc1, per output point. */
  const pcl::PointCloud<pcl::PrincipalCurvatures>& getPrincipalCurvatures() const { return curvatures_; }
  /** \brief Output points that failed (NaN) in the last call, query points that were NaN included. */
  std::size_t getFailedCount() const { return failed_; }
  /** \brief Points of the last call that the simple operator finished (see
   *  ProjectionOptions::fallback_to_simple): on the surface, but not orthogonal foot points. */
  std::size_t getFallbackCount() const { return fallback_; }
  /** \brief Input points skipped as samples because a coordinate or support was not finite. */
  std::size_t getSkippedInputCount() const { return skipped_; }

  /** \brief Query points finished so far by a running process() (safe to read from another
   *  thread, e.g. for a progress display; counts in steps of 256), and their total. */
  std::size_t getProcessedCount() const { return processed_.load(std::memory_order_relaxed); }
  std::size_t getQueryCount() const { return query_count_.load(std::memory_order_relaxed); }

protected:
  void performProcessing(PointCloudOut& output) override;

private:
  std::shared_ptr<PointSetSurface> buildSurface();

  SearchPtr search_;
  typename QueryCloud::ConstPtr query_;
  PSSProjectionOptions options_;
  std::shared_ptr<const PointSetSurface> surface_;
  std::vector<PointStatus> status_;
  std::vector<int> iterations_;
  pcl::PointCloud<pcl::PrincipalCurvatures> curvatures_;
  std::size_t failed_ = 0;
  std::size_t skipped_ = 0;
  std::size_t fallback_ = 0;
  std::atomic<std::size_t> processed_{0};
  std::atomic<std::size_t> query_count_{0};

  using pcl::PCLBase<PointInT>::input_;
  using pcl::PCLBase<PointInT>::indices_;
  using pcl::PCLBase<PointInT>::fake_indices_;
};

}  // namespace pss

#ifdef PSS_NO_PRECOMPILE
#include <pss/surface/impl/pss_projection.hpp>
#endif
