#pragma once
#include <pss/floaters/floater_resampling.h>

#include <pss/common/exceptions.h>
#include <pss/surface/cloud_samples.h>
#include <pss/surface/point_set_surface.h>

#include <pcl/common/point_tests.h>

#include <string>
#include <vector>

namespace pss {

template <typename PointInT>
void FloaterResampling<PointInT>::performProcessing(PointCloudOut& output) {
  const std::string fn = "FloaterResampling::process: ";
  if (input_->empty()) throw InvalidInputError(fn + "the input cloud is empty");
  if (!region_.isEmpty() && !initial_) throw InvalidInputError(fn + "a region needs initial samples (setInitialSamples)");
  SupportSetup setup = supportSetup(SupportOptions(), options_.threads, "FloaterResampling::process");
  if (setup.radius <= 0.0 && setup.k <= 0 && !usesOwnSupports<PointInT>(SupportSetup())) setup.k = 16;
  setup.min_samples = 4;
  SampleExtraction ex;
  const SurfaceSamples samples = setupSupports(*input_, indices_.get(), setup, ex);
  skipped_ = ex.skipped;
  const PointSetSurface surface(samples, surface_options_);
  if (initial_) {
    std::vector<Eigen::Vector3d> x;
    std::vector<char> fixed;
    std::vector<int> source;  // initial index of every floater
    for (std::size_t i = 0; i < initial_->size(); ++i) {
      const PointRadius& p = (*initial_)[i];
      if (!pcl::isXYZFinite(p)) continue;
      x.push_back(p.getVector3fMap().template cast<double>());
      fixed.push_back(!region_.isEmpty() && !region_.contains(x.back()));
      source.push_back(static_cast<int>(i));
    }
    if (x.empty()) throw InvalidInputError(fn + "the initial samples have no finite point");
    result_ = resampleFloaters(surface, x, &fixed, options_);
    output.clear();
    // Fixed samples first, as they were (bit for bit), then the resampled ones.
    for (std::size_t a = 0; a < x.size(); ++a)
      if (fixed[a]) output.push_back((*initial_)[source[a]]);
  } else {
    result_ = resampleFloaters(surface, options_);
    output.clear();
  }
  for (std::size_t i = 0; i < result_.positions.size(); ++i) {
    if (result_.fixed[i]) continue;
    PointRadius p;
    p.getVector3fMap() = result_.positions[i].cast<float>();
    p.getNormalVector3fMap() = result_.normals[i].cast<float>();
    p.data[3] = 1.0f;
    p.data_n[3] = 0.0f;
    p.radius = static_cast<float>(result_.radii[i]);
    output.push_back(p);
  }
  output.width = static_cast<std::uint32_t>(output.size());
  output.height = 1;
  output.is_dense = true;
  output.header = input_->header;
  output.sensor_origin_ = input_->sensor_origin_;
  output.sensor_orientation_ = input_->sensor_orientation_;
}

}  // namespace pss
