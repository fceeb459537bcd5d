// Tests of pss/ellipsoids/covariance_ellipsoid.h: the covariance ellipsoid of one sample (seed
// 8.3.1, eq. 8.11-8.14, math.md section 7): gamma_k, the scaled eigen axes about the point, the
// clamps of the normal axis and the degenerate cases.
#include <pss/common/ellipsoid.h>
#include <pss/ellipsoids/covariance_ellipsoid.h>

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <cmath>

namespace {

using pss::EllipsoidStatus;

// ---------------------------------------------------------------------------------------------
// Math layer


TEST(CovarianceGamma, Eq813) {
  EXPECT_DOUBLE_EQ(pss::covarianceGamma(1), 1.0);
  EXPECT_DOUBLE_EQ(pss::covarianceGamma(16), 0.5);  // (2 + 4) / 12
  EXPECT_NEAR(pss::covarianceGamma(1000000), 1.0 / 3.0, 1e-3);
}

TEST(EstimateCovarianceEllipsoid, AxesAreScaledEigenvaluesAboutThePoint) {
  // Four neighbours at (+-2, 0, 0) and (0, +-1, 0): Sigma about p = diag(2, 0.5, 0).
  Eigen::Matrix3Xd nb(3, 4);
  nb << 2, -2, 0, 0, 0, 0, 1, -1, 0, 0, 0, 0;
  pss::CovarianceEllipsoidOptions opt;
  opt.min_coverage = 0.0;
  const auto e = pss::estimateCovarianceEllipsoid(Eigen::Vector3d::Zero(), nb, opt);
  ASSERT_EQ(e.status, EllipsoidStatus::Ok);
  const double g = pss::covarianceGamma(4);
  EXPECT_NEAR(e.ellipsoid.a1, std::sqrt(2.0 / g), 1e-12);
  EXPECT_NEAR(e.ellipsoid.a2, std::sqrt(0.5 / g), 1e-12);
  EXPECT_NEAR(e.ellipsoid.a3, 0.5 * e.ellipsoid.a2, 1e-12);  // eta clamp, flat data
  EXPECT_NEAR(std::abs(e.ellipsoid.t1.x()), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(e.ellipsoid.normal.z()), 1.0, 1e-12);
  EXPECT_NEAR(e.ellipsoid.t1.cross(e.ellipsoid.t2).dot(e.ellipsoid.normal), 1.0, 1e-12);  // right-handed
  EXPECT_TRUE(e.ellipsoid.isValid());
  // Collinear and too few neighbours are degenerate.
  Eigen::Matrix3Xd line(3, 4);
  line << 1, 2, -1, -2, 0, 0, 0, 0, 0, 0, 0, 0;
  EXPECT_EQ(pss::estimateCovarianceEllipsoid(Eigen::Vector3d::Zero(), line, opt).status, EllipsoidStatus::Degenerate);
  EXPECT_EQ(pss::estimateCovarianceEllipsoid(Eigen::Vector3d::Zero(), nb.leftCols(2), opt).status,
            EllipsoidStatus::Degenerate);
}

TEST(EstimateCovarianceEllipsoid, NormalAxisClampFollowsTheSagitta) {
  // Neighbours on the sphere of radius R around the point (R, 0, 0)... here z = (u^2 + v^2) / (2R).
  const double R = 2.0;
  Eigen::Matrix3Xd nb(3, 24);
  for (int j = 0; j < 24; ++j) {
    const double a = 2 * M_PI * j / 12.0, r = j < 12 ? 0.3 : 0.6;
    const double u = r * std::cos(a), v = r * std::sin(a) * (j < 12 ? 1.0 : 1.0);
    nb.col(j) = Eigen::Vector3d(u, v, (u * u + v * v) / (2 * R));
  }
  pss::CovarianceEllipsoidOptions opt;
  opt.normal_axis_ratio = 0.0;
  opt.sphere_ratio = 2.0;  // keep the ellipsoid
  opt.min_coverage = 0.0;
  const auto e = pss::estimateCovarianceEllipsoid(Eigen::Vector3d::Zero(), nb, opt);
  ASSERT_EQ(e.status, EllipsoidStatus::Ok);
  EXPECT_NEAR(e.k_max, 1.0 / R, 1e-6);
  EXPECT_NEAR(e.sagitta, e.ellipsoid.a1 * e.ellipsoid.a1 / (2 * R), 1e-3 * e.sagitta);
  EXPECT_NEAR(e.ellipsoid.a3, 2.0 * e.sagitta, 1e-12);
}
}  // namespace
