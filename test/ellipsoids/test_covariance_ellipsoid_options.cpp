// Tests of pss/ellipsoids/covariance_ellipsoid_options.h: the defaults are the documented ones
// (the header's ///< comments, math.md section 7), and the pipeline (estimateCovarianceEllipsoids,
// which the PCL adapter calls) rejects invalid options with an error naming the option.
#include <pss/ellipsoids/covariance_ellipsoid_options.h>
#include <pss/ellipsoids/covariance_ellipsoid_pipeline.h>

#include "support/ellipsoid_fixtures.h"
#include "support/expect_invalid.h"
#include "support/samplers.h"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <limits>
#include <string>
#include <vector>

namespace {

using pss::CovarianceEllipsoidOptions;
using pss::test::expectInvalid;

TEST(CovarianceEllipsoidOptions, DefaultsAreTheDocumentedValues) {
  const CovarianceEllipsoidOptions o;
  EXPECT_EQ(o.normal_axis_ratio, 0.5);  // eta = 0.5 default: a3 >= eta a2 (math.md section 7)
  EXPECT_EQ(o.sagitta_factor, 2.0);     // a3 >= 2 sagitta (math.md section 7)
  EXPECT_EQ(o.sphere_ratio, 0.9);       // spheres when a2 / a1 >= 0.9 (math.md section 7)
  EXPECT_EQ(o.scale, 1.0);              // overlap scale s >= 1, default 1 (math.md section 7)
  EXPECT_EQ(o.min_coverage, 0.8);       // fraction of N_i inside E_i >= 0.8 (math.md section 7)
  EXPECT_TRUE(o.symmetrize);            // N_i = kNN(i) u { j : i in kNN(j) } (math.md section 7, step 1)
  EXPECT_EQ(o.sectors, 0);              // the seed's estimation: no sectors
  EXPECT_EQ(o.sector_count, 2);
  EXPECT_TRUE(o.orient);    // MST propagation without input normals
  EXPECT_EQ(o.threads, 0);  // all threads
  // Value-initialised and default-constructed alike (every default in the struct).
  const CovarianceEllipsoidOptions v{};
  EXPECT_EQ(v.normal_axis_ratio, o.normal_axis_ratio);
  EXPECT_EQ(v.min_coverage, o.min_coverage);
  EXPECT_EQ(v.sector_count, o.sector_count);
  EXPECT_EQ(v.orient, o.orient);
}

class InvalidOptions : public ::testing::Test {
protected:
  void expectRejected(const CovarianceEllipsoidOptions& o, const std::string& needle) {
    expectInvalid([&] { pss::estimateCovarianceEllipsoids(pos_, {}, 16, o); },
                  "estimateCovarianceEllipsoids: " + needle);
  }
  std::vector<Eigen::Vector3d> pos_ = pss::test::positionsOf(pss::test::sphere(300, 1.0, 0.0, 4));
};

TEST_F(InvalidOptions, ScaleMustBePositiveAndFinite) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (double bad : {0.0, -1.0, nan, inf}) {
    CovarianceEllipsoidOptions o;
    o.scale = bad;
    expectRejected(o, "scale = ");
  }
  CovarianceEllipsoidOptions o;
  o.scale = -2.0;
  expectRejected(o, "scale = -2");
}

TEST_F(InvalidOptions, MinCoverageMustBeAFraction) {
  for (double bad : {-0.1, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    CovarianceEllipsoidOptions o;
    o.min_coverage = bad;
    expectRejected(o, "min_coverage = ");
  }
  CovarianceEllipsoidOptions o;
  o.min_coverage = 1.5;
  expectRejected(o, "min_coverage = 1.5");
}

TEST_F(InvalidOptions, ClampsMustNotBeNegative) {
  // One message names the three (normal_axis_ratio, sagitta_factor, sphere_ratio).
  for (double bad : {-0.5, std::numeric_limits<double>::quiet_NaN()}) {
    for (int field = 0; field < 3; ++field) {
      CovarianceEllipsoidOptions o;
      (field == 0 ? o.normal_axis_ratio : field == 1 ? o.sagitta_factor : o.sphere_ratio) = bad;
      expectRejected(o, "normal_axis_ratio, sagitta_factor and sphere_ratio must be >= 0");
    }
  }
}

TEST_F(InvalidOptions, SectorsAreOffOrAtLeastThree) {
  for (int bad : {-1, 1, 2}) {
    CovarianceEllipsoidOptions o;
    o.sectors = bad;
    expectRejected(o, "sectors = " + std::to_string(bad) + " must be 0 (off) or at least 3");
  }
  CovarianceEllipsoidOptions o;
  o.sectors = 8;
  o.sector_count = 0;
  expectRejected(o, "sector_count = 0 must be at least 1");
}

TEST_F(InvalidOptions, BoundaryValuesAreAccepted) {
  std::vector<CovarianceEllipsoidOptions> good(9);
  good[0].min_coverage = 0.0;
  good[1].min_coverage = 1.0;
  good[2].scale = 1e-3;
  good[3].normal_axis_ratio = 0.0;
  good[3].sagitta_factor = 0.0;
  good[4].sphere_ratio = 0.0;
  good[5].sphere_ratio = 2.0;  // > 1: never a sphere
  good[6].sectors = 3;
  good[6].sector_count = 1;
  good[7].sector_count = 0;  // ignored with sectors off
  good[8].threads = -1;      // as 0: all threads
  for (std::size_t i = 0; i < good.size(); ++i) {
    std::size_t n = 0;
    EXPECT_NO_THROW(n = pss::estimateCovarianceEllipsoids(pos_, {}, 16, good[i]).size()) << i;
    EXPECT_EQ(n, pos_.size()) << i;
  }
}

}  // namespace
