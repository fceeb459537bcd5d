#pragma once
/** \file floater_resampling.h
 *  \brief PCL adapter of the floater resampling (seed 8.3.3, math.md section 9): a cloud in,
 *  an even, feature-adaptive sampling of its point set surface out (pss::PointRadius with the
 *  exact normal and a support radius proportional to the local spacing, so that the output
 *  defines a point set surface of its own).
 *
 *  \code
 *  pss::FloaterResampling<pcl::PointNormal> fr;
 *  fr.setInputCloud(scan);
 *  fr.setKSearch(16);                 // the input surface's supports (default: k = 16)
 *  pss::FloaterOptions o;
 *  o.rho = 0.3;                       // spacing 0.3 x the local feature size
 *  fr.setOptions(o);
 *  pcl::PointCloud<pss::PointRadius> samples;
 *  fr.process(samples);
 *  \endcode
 *  Local resampling: setInitialSamples(previous output) and setRegion(box) move, split and
 *  kill only the samples inside the box; every sample outside is copied to the output as it
 *  was, bit for bit and first, in its order. Results are identical for any thread count. */
#include <pss/common/point_types.h>
#include <pss/floaters/floater_resampler.h>
#include <pss/surface/support_setup.h>

#include <pcl/point_cloud.h>
#include <pcl/surface/processing.h>

#include <Eigen/Geometry>

#include <memory>

namespace pss {

template <typename PointInT>
class FloaterResampling : public pcl::CloudSurfaceProcessing<PointInT, PointRadius>, public SupportParameters {
public:
  using Ptr = std::shared_ptr<FloaterResampling<PointInT>>;
  using ConstPtr = std::shared_ptr<const FloaterResampling<PointInT>>;
  using PointCloudOut = pcl::PointCloud<PointRadius>;

  FloaterResampling() = default;
  ~FloaterResampling() override = default;

  void setOptions(const FloaterOptions& options) { options_ = options; }
  const FloaterOptions& getOptions() const { return options_; }
  /** \brief The input surface's options (kernel, normals, off-center limit). */
  void setSurfaceOptions(const SurfaceOptions& options) { surface_options_ = options; }
  const SurfaceOptions& getSurfaceOptions() const { return surface_options_; }

  /** \brief Start from these samples instead of a random subset of the input (e.g. the
   *  output of an earlier call); null: a random subset. */
  void setInitialSamples(const typename PointCloudOut::ConstPtr& samples) { initial_ = samples; }
  /** \brief Local resampling: only initial samples inside this box are resampled (needs
   *  setInitialSamples); an empty box (the default) resamples everything. */
  void setRegion(const Eigen::AlignedBox3d& region) { region_ = region; }

  /** \brief Iterations, population per iteration, stop reason and lfs of the last call. */
  const FloaterResult& getResult() const { return result_; }
  /** \brief Input points of the last call left out because a coordinate was not finite. */
  std::size_t getSkippedCount() const { return skipped_; }

protected:
  void performProcessing(PointCloudOut& output) override;

private:
  FloaterOptions options_;
  SurfaceOptions surface_options_;
  typename PointCloudOut::ConstPtr initial_;
  Eigen::AlignedBox3d region_;
  FloaterResult result_;
  std::size_t skipped_ = 0;

  using pcl::PCLBase<PointInT>::input_;
  using pcl::PCLBase<PointInT>::indices_;
};

}  // namespace pss

#ifdef PSS_NO_PRECOMPILE
#include <pss/floaters/impl/floater_resampling.hpp>
#endif
