// Tests of pss/ellipsoids/ellipsoid_sink.h: EstimateVectorSink (put stores the estimate of an
// index, flip negates n and t2 and keeps [t1 t2 n] right-handed) and the calls the pipeline
// makes on a sink (put once per index, flips after all puts, at most once per index).
#include <pss/ellipsoids/covariance_ellipsoid_pipeline.h>
#include <pss/ellipsoids/ellipsoid_sink.h>

#include "ellipsoids/estimate_fixtures.h"
#include "support/ellipsoid_fixtures.h"
#include "support/samplers.h"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <atomic>
#include <cstddef>
#include <vector>

namespace {

using pss::EllipsoidEstimate;
using pss::EllipsoidStatus;
using pss::detail::EstimateVectorSink;
using pss::test::handedness;
using pss::test::positionsOf;
using pss::test::sameBits;

EllipsoidEstimate someEstimate(std::uint64_t seed) {
  pss::test::Rng rng(seed);
  EllipsoidEstimate e;
  e.ellipsoid = pss::test::randomEllipsoid(rng);
  e.status = EllipsoidStatus::Ok;
  e.neighbors = 17;
  e.sagitta = 0.01;
  e.k_max = 2.5;
  e.coverage_scale = 1.25;
  return e;
}

TEST(EstimateVectorSink, HoldsOneDegenerateEstimatePerIndex) {
  const EstimateVectorSink sink(5);
  ASSERT_EQ(sink.out.size(), 5u);
  for (const auto& e : sink.out) {
    EXPECT_EQ(e.status, EllipsoidStatus::Degenerate);
    EXPECT_EQ(e.neighbors, 0);
  }
  EXPECT_TRUE(EstimateVectorSink(0).out.empty());
}

TEST(EstimateVectorSink, PutStoresTheEstimateAtItsIndex) {
  EstimateVectorSink sink(4);
  const EllipsoidEstimate a = someEstimate(1), b = someEstimate(2);
  pss::detail::EllipsoidSink& base = sink;  // called through the interface, as the pipeline does
  base.put(2, a);
  base.put(0, b);
  EXPECT_TRUE(sameBits(sink.out[2], a));
  EXPECT_TRUE(sameBits(sink.out[0], b));
  EXPECT_EQ(sink.out[1].status, EllipsoidStatus::Degenerate);
  EXPECT_EQ(sink.out[3].status, EllipsoidStatus::Degenerate);
  base.put(2, b);  // a later put replaces
  EXPECT_TRUE(sameBits(sink.out[2], b));
}

TEST(EstimateVectorSink, FlipNegatesNormalAndT2AndKeepsTheFrameRightHanded) {
  EstimateVectorSink sink(3);
  for (int i = 0; i < 3; ++i) sink.put(i, someEstimate(10 + i));
  const auto before = sink.out;
  ASSERT_NEAR(handedness(before[1].ellipsoid), 1.0, 1e-12);
  pss::detail::EllipsoidSink& base = sink;
  base.flip(1);
  const auto& e = sink.out[1].ellipsoid;
  const auto& b = before[1].ellipsoid;
  EXPECT_TRUE(pss::test::isFlipOf(e, b));  // n and t2 negated, nothing else changed
  EXPECT_NEAR(handedness(e), 1.0, 1e-12);
  // The rest of the estimate and the other indices are untouched.
  EXPECT_EQ(sink.out[1].status, before[1].status);
  EXPECT_EQ(sink.out[1].neighbors, before[1].neighbors);
  EXPECT_EQ(sink.out[1].coverage_scale, before[1].coverage_scale);
  EXPECT_TRUE(sameBits(sink.out[0], before[0]));
  EXPECT_TRUE(sameBits(sink.out[2], before[2]));
  // Flipping back restores it bit for bit.
  base.flip(1);
  EXPECT_TRUE(sameBits(sink.out[1], before[1]));
}

// Counts the pipeline's calls; stores like EstimateVectorSink.
class RecordingSink : public EstimateVectorSink {
public:
  explicit RecordingSink(std::size_t n) : EstimateVectorSink(n), puts(n), flips(n, 0) {}
  void put(int i, const EllipsoidEstimate& e) override {
    EstimateVectorSink::put(i, e);
    puts[i].fetch_add(1);
    put_total.fetch_add(1);
  }
  void flip(int i) override {
    EstimateVectorSink::flip(i);
    ++flips[i];
    if (put_total.load() != out.size()) flip_before_all_puts = true;
  }
  std::vector<std::atomic<int>> puts;  // put() from several threads
  std::atomic<std::size_t> put_total{0};
  std::vector<int> flips;  // flip() serially
  bool flip_before_all_puts = false;
};

TEST(EllipsoidSink, PipelinePutsEveryIndexOnceAndFlipsAfterwards) {
  const auto pos = positionsOf(pss::test::fibonacciSphere(3000, 1.0));
  pss::CovarianceEllipsoidOptions opt;
  opt.threads = 2;
  RecordingSink sink(pos.size());
  pss::detail::estimateCovarianceEllipsoids(pos, {}, 16, opt, nullptr, sink, nullptr);
  int flipped = 0;
  for (std::size_t i = 0; i < pos.size(); ++i) {
    EXPECT_EQ(sink.puts[i].load(), 1) << i;
    EXPECT_LE(sink.flips[i], 1) << i;
    flipped += sink.flips[i];
  }
  EXPECT_GT(flipped, 0);  // the propagated orientation goes through flip()
  EXPECT_FALSE(sink.flip_before_all_puts);
  // The sink's flips make the orientation: the same result as the vector API, all outward.
  const auto ref = pss::estimateCovarianceEllipsoids(pos, {}, 16, opt);
  for (std::size_t i = 0; i < pos.size(); ++i) EXPECT_TRUE(sameBits(sink.out[i], ref[i])) << i;
  EXPECT_EQ(pss::test::outwardCount(sink.out), int(pos.size()));
  // With reference normals the estimates arrive oriented: no flip.
  RecordingSink by_reference(pos.size());
  pss::detail::estimateCovarianceEllipsoids(pos, pos, 16, opt, nullptr, by_reference, nullptr);
  for (std::size_t i = 0; i < pos.size(); ++i) {
    EXPECT_EQ(by_reference.puts[i].load(), 1) << i;
    EXPECT_EQ(by_reference.flips[i], 0) << i;
  }
  EXPECT_EQ(pss::test::outwardCount(by_reference.out), int(pos.size()));
}

}  // namespace
