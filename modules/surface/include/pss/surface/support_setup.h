#pragma once
/** \file support_setup.h
 *  \brief The supports of the samples of a cloud, set up once for every adapter and tool: one
 *  global radius (seed eq. 8.1), per-point radii from the k-th nearest neighbour (eq. 8.5,
 *  math.md section 1), or the cloud's own pss::PointRadius / pss::PointEllipsoid supports
 *  (eqs. 8.5, 8.6).
 *
 *  \code
 *  pss::SupportSetup setup;
 *  setup.k = 16;                          // h_i = 1.5 x distance to the 16th neighbour
 *  pss::SampleExtraction ex;
 *  pss::SurfaceSamples samples = pss::setupSupports(*cloud, nullptr, setup, ex);
 *  pss::PointSetSurface surface(samples, surface_options);
 *  \endcode
 *  Cost: one kNN search of the samples for per-point radii (O(N log N), parallel), else a copy. */
#include <pss/surface/cloud_samples.h>
#include <pss/surface/scale_selection.h>
#include <pss/surface/surface_samples.h>

#include <pcl/point_cloud.h>
#include <pcl/search/search.h>
#include <pcl/types.h>

#include <cstddef>
#include <string>
#include <vector>

namespace pss {

/** \brief How per-point radii are derived and whether a cloud's own supports are used: the
 *  part of the support choice that the adapters take through setOptions (the radius or k
 *  itself comes from setSearchRadius / setKSearch, PCL's knobs). */
struct SupportOptions {
  double radius_scale = 1.5;       ///< with a k: h_i = radius_scale x distance to the k-th neighbour (eq. 8.5), > 0
  bool use_point_supports = true;  ///< with neither radius nor k, pss::PointRadius / pss::PointEllipsoid clouds use their own supports
  /** With neither radius nor k (nor own supports): per-point radii chosen from the data
   *  (pss::selectScales, math.md section 2b [recon]), the default of the adapters and tools.
   *  false: such a request is an error, as PCL's MovingLeastSquares without a radius. */
  bool select_scale = true;
  ScaleSelectionOptions scale;  ///< the options of that selection (the adapters set its kernel from their surface options)
};

/** \brief One support request: a global radius, a k, the cloud's own supports, or (with none of
 *  them) radii chosen from the data (SupportOptions::select_scale). */
struct SupportSetup {
  double radius = 0.0;     ///< > 0 (and finite): one global radius h for every sample (eq. 8.1); takes precedence over k
  int k = 0;               ///< > 0 (and no radius): per-point radii from the k-th nearest neighbour (eq. 8.5), k >= 3
  SupportOptions options;  ///< radius_scale of k, own supports
  /** A radius or k was asked for explicitly (an adapter's setSearchRadius / setKSearch): then
   *  neither being valid is an error, not a request for radii chosen from the data. */
  bool requested = false;
  int threads = 0;         ///< OpenMP threads of the kNN search, 0 = all (OMP_NUM_THREADS honoured); the radii do not depend on it
  std::size_t min_samples = 1;  ///< fewer usable samples than this: InvalidInputError (meshing asks for 4)
  /** Search the k nearest neighbours in float coordinates relative to the first sample
   *  instead of in the cloud's own coordinates. The distances differ in their last bits:
   *  for float clouds the cloud's own coordinates are exact and the relative ones are rounded
   *  once more (relative coordinates would only pay off for positions that are not floats).
   *  PSSReconstruction sets it because its radii have always been computed this way; with it
   *  the pcl::search given to setupSupports is not used. */
  bool relative_coordinates = false;
  std::string caller = "pss::setupSupports";  ///< the function named at the start of error messages
};

/** \brief PCL's support knobs of an adapter: setSearchRadius (one global radius h, eq. 8.1) or
 *  setKSearch (per-point radii from the k-th neighbour, eq. 8.5), each clearing the other, and
 *  the SupportSetup they ask for. A base of every adapter that builds a surface from a cloud. */
class SupportParameters {
public:
  /** \brief Global support radius h (eq. 8.1). Clears any k set before. */
  void setSearchRadius(double radius) {
    radius_ = radius;
    k_ = 0;
    requested_ = true;
  }
  double getSearchRadius() const { return radius_; }

  /** \brief Per-point radii h_i = radius_scale x distance to the k-th neighbour (eq. 8.5).
   *  Clears any radius set before. */
  void setKSearch(int k) {
    k_ = k;
    radius_ = 0.0;
    requested_ = true;
  }
  int getKSearch() const { return k_; }

protected:
  /** \brief The request of these knobs with \a options, \a threads and the caller's name. */
  SupportSetup supportSetup(const SupportOptions& options, int threads, const std::string& caller) const {
    SupportSetup setup;
    setup.radius = radius_;
    setup.k = k_;
    setup.requested = requested_;
    setup.options = options;
    setup.threads = threads;
    setup.caller = caller;
    return setup;
  }

  double radius_ = 0.0;
  int k_ = 0;
  bool requested_ = false;  ///< setSearchRadius or setKSearch was called
};

/** \brief Whether a cloud of \a PointT gets its own supports under \a setup (a type with
 *  supports, use_point_supports, and neither a radius nor a k). */
template <typename PointT>
bool usesOwnSupports(const SupportSetup& setup) {
  return hasOwnSupport<PointT>() && setup.options.use_point_supports && setup.radius <= 0.0 && setup.k <= 0;
}

/** \brief Math layer of eq. 8.5: h_i = radius_scale x d_i from the distances d_i of every
 *  sample to its k-th neighbour. A radius that is not positive or not finite (duplicated
 *  points give d_k = 0) becomes the median of the finite radii.
 *  \param[in] kth_distances  d_i, one per sample (not empty)
 *  \param[in] k              the neighbour rank (named in the error message)
 *  \param[in] radius_scale   the factor, > 0
 *  \param[in] caller         the function named in error messages
 *  \throws InvalidInputError on a non-positive scale, empty distances or a median radius that
 *  is not positive (more than half of the samples coincide with their k neighbours) */
std::vector<double> perPointRadii(const std::vector<double>& kth_distances, int k, double radius_scale,
                                  const std::string& caller = "pss::perPointRadii");

/** \brief The finite points of \a cloud (restricted to \a indices when not null; see
 *  samplesFromCloud) as samples with the supports \a setup asks for.
 *  \param[out] extraction  which cloud points became samples, and how many were skipped
 *  \throws InvalidInputError (message starting with setup.caller) on fewer than min_samples
 *  samples, neither a positive radius nor k >= 3 (nor own supports, nor scale selection), k
 *  >= the number of samples, a non-positive radius_scale, or radii that are mostly zero */
template <typename PointT>
SurfaceSamples setupSupports(const pcl::PointCloud<PointT>& cloud, const pcl::Indices* indices,
                             const SupportSetup& setup, SampleExtraction& extraction);

/** \brief As above; the k-nearest-neighbour radii are searched with \a search (set to a copy
 *  of the samples' points; a KdTree when null), as pcl::MovingLeastSquares takes its search. */
template <typename PointT>
SurfaceSamples setupSupports(const pcl::PointCloud<PointT>& cloud, const pcl::Indices* indices,
                             const SupportSetup& setup, const typename pcl::search::Search<PointT>::Ptr& search,
                             SampleExtraction& extraction);

}  // namespace pss
