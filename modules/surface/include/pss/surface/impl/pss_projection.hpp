#pragma once
#include <pss/common/detail/util.h>
#include <pss/surface/pss_projection.h>

#include <pss/common/exceptions.h>
#include <pss/common/morton.h>
#include <pss/surface/support_setup.h>

#include <pcl/console/print.h>

#include <omp.h>

#include <algorithm>
#include <parallel/algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

namespace pss {

template <typename PointInT>
std::shared_ptr<PointSetSurface> PSSProjection<PointInT>::buildSurface() {
  SupportSetup setup = this->supportSetup(options_.support, options_.threads, "PSSProjection::process");
  setup.options.scale.kernel = options_.surface.kernel;
  if (setup.options.scale.residual_bias == 0.0 && options_.bias_correction)
    setup.options.scale.residual_bias = kCorrectedResidualBias;
  // All input points are samples (indices select the points to project, as in PCL's MLS).
  SampleExtraction ex;
  const SurfaceSamples samples = setupSupports(*input_, nullptr, setup, search_, ex);
  skipped_ = ex.skipped;
  SurfaceOptions so = options_.surface;
  so.bias_correction = options_.bias_correction;
  so.threads = options_.threads;
  return std::make_shared<PointSetSurface>(samples, so);
}

template <typename PointInT>
void PSSProjection<PointInT>::performProcessing(PointCloudOut& output) {
  // PointSetSurface::project checks these too, but an exception must not leave the OpenMP loop.
  if (!(options_.projection.tolerance > 0.0))
    throw InvalidInputError("PSSProjection::process: projection tolerance = " +
                            std::to_string(options_.projection.tolerance) + " must be positive");
  if (options_.projection.max_iterations < 1)
    throw InvalidInputError("PSSProjection::process: projection max_iterations = " +
                            std::to_string(options_.projection.max_iterations) + " must be at least 1");
  auto surface = buildSurface();
  surface_ = surface;

  // Query points: the separate query cloud, or the input's indexed points.
  const bool separate = static_cast<bool>(query_);
  const std::size_t m = separate ? query_->size() : indices_->size();
  output.clear();
  output.resize(m);
  if (separate) {
    output.width = query_->width;
    output.height = query_->height;
  } else if (fake_indices_ && input_->isOrganized()) {
    output.width = input_->width;
    output.height = input_->height;
  } else {
    output.width = static_cast<std::uint32_t>(m);
    output.height = 1;
  }
  if (output.width * output.height != m) {
    output.width = static_cast<std::uint32_t>(m);
    output.height = 1;
  }
  output.header = input_->header;
  status_.assign(m, PointStatus::InvalidInput);
  iterations_.assign(m, 0);
  curvatures_.clear();
  curvatures_.resize(m);
  curvatures_.width = output.width;
  curvatures_.height = output.height;

  const int threads = detail::threadCount(options_.threads);
  const ProjectionOptions popt = options_.projection;
  const std::int64_t count = static_cast<std::int64_t>(m);
  auto queryPoint = [&](std::int64_t j) {
    if (separate) {
      const auto& q = (*query_)[j];
      return Eigen::Vector3d(q.x, q.y, q.z);
    }
    const auto& p = (*input_)[(*indices_)[j]];
    return Eigen::Vector3d(p.x, p.y, p.z);
  };
  // Visit the queries in spatial (Morton) order: neighbouring queries share cache lines of
  // the index and the samples. Each result depends only on its own query point, so the
  // order (and the thread count) does not change any output value.
  std::vector<std::uint32_t> order(m);
  {
    const double cell = surface->typicalRadius();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
    for (std::int64_t j = 0; j < count; ++j) {
      const Eigen::Vector3d x = queryPoint(j);
      if (x.allFinite()) lo = lo.cwiseMin(x);
    }
    std::vector<std::pair<std::uint64_t, std::uint32_t>> keys(m);
#pragma omp parallel for schedule(static) num_threads(threads)
    for (std::int64_t j = 0; j < count; ++j)
      keys[j] = {mortonKey(queryPoint(j), lo, cell), static_cast<std::uint32_t>(j)};
    if (threads > 1)  // unique keys: a unique order, whatever the algorithm
      __gnu_parallel::sort(keys.begin(), keys.end(), __gnu_parallel::default_parallel_tag(threads));
    else
      std::sort(keys.begin(), keys.end());
    for (std::size_t j = 0; j < m; ++j) order[j] = keys[j].second;
  }
  std::vector<unsigned char> fallback(m, 0);
  processed_.store(0, std::memory_order_relaxed);
  query_count_.store(m, std::memory_order_relaxed);
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
  for (std::int64_t t = 0; t < count; ++t) {
    if ((t & 255) == 255) processed_.fetch_add(256, std::memory_order_relaxed);
    const std::int64_t j = order[t];
    const Eigen::Vector3d x = queryPoint(j);
    pcl::PointNormal& o = output[j];
    pcl::PrincipalCurvatures& pc = curvatures_[j];
    const ProjectionResult r = surface->project(x, popt);
    status_[j] = r.status;
    iterations_[j] = r.iterations;
    fallback[j] = r.used_fallback && r.ok();
    detail::storeProjection(r, popt.compute_curvature, o, pc);
  }
  processed_.store(m, std::memory_order_relaxed);
  fallback_ = 0;
  for (unsigned char f : fallback) fallback_ += f;
  failed_ = 0;
  for (PointStatus s : status_)
    if (s != PointStatus::Ok) ++failed_;
  output.is_dense = failed_ == 0;
  curvatures_.is_dense = output.is_dense;
  if (failed_ > 0)
    PCL_DEBUG("[pss::PSSProjection::process] %zu of %zu points failed to project\n", failed_, m);
}

}  // namespace pss
