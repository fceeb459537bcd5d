#pragma once
/** \file ellipsoid_sink.h
 *  \brief Receivers of the estimates of the pipeline (covariance_ellipsoid_pipeline.h), so that
 *  callers with an output of their own (the PCL adapter's cloud) need no intermediate array. */
#include <pss/ellipsoids/covariance_ellipsoid.h>

#include <cstddef>
#include <vector>

namespace pss {
namespace detail {

/** \brief Receiver of the estimates of the pipeline below, so that callers with an output of
 *  their own (the PCL adapter's cloud) need no intermediate array of EllipsoidEstimate. */
class EllipsoidSink {
public:
  virtual ~EllipsoidSink() = default;
  /** The estimate of caller index i, oriented by the reference normals when there are any;
   *  called once per index, from several threads at once. */
  virtual void put(int i, const EllipsoidEstimate& estimate) = 0;
  /** Flip n and t2 of caller index i (propagated orientation); called after every put(),
   *  serially, at most once per index. */
  virtual void flip(int i) = 0;
};

/** \brief A sink into a vector of estimates, one per caller index. */
class EstimateVectorSink : public EllipsoidSink {
public:
  explicit EstimateVectorSink(std::size_t n) : out(n) {}
  void put(int i, const EllipsoidEstimate& estimate) override;
  void flip(int i) override;
  std::vector<EllipsoidEstimate> out;
};

}  // namespace detail
}  // namespace pss
