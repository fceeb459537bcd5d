// Tests of pss/common/symmetric_eigen.h: symmetric 3x3 eigen decomposition, eigenvector derivative,
// orthonormal frames.
#include <pss/common/symmetric_eigen.h>

#include "support/samplers.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <cmath>

namespace {

using pss::test::Rng;

Eigen::Matrix3d randomRotation(Rng& rng) {
  Eigen::Quaterniond q(rng.normal(), rng.normal(), rng.normal(), rng.normal());
  q.normalize();
  return q.toRotationMatrix();
}

// Symmetric matrix with prescribed eigenvalues in a random frame, so that eigenvalue gaps
// (and hence the conditioning of the eigenvectors) are controlled.
Eigen::Matrix3d randomSymmetric(Rng& rng, const Eigen::Vector3d& lambda) {
  const Eigen::Matrix3d R = randomRotation(rng);
  return R * lambda.asDiagonal() * R.transpose();
}

Eigen::Matrix3d randomSymmetric(Rng& rng) {
  Eigen::Matrix3d a;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) a(i, j) = rng.uniform(-1.0, 1.0);
  return 0.5 * (a + a.transpose());
}

TEST(Eigen3, DecompositionOfRandomSymmetricMatrices) {
  Rng rng(11);
  for (int t = 0; t < 2000; ++t) {
    const Eigen::Matrix3d m = randomSymmetric(rng);
    const pss::SymmetricEigen3 e = pss::eigenSymmetric3(m);
    const double scale = m.norm();
    EXPECT_LE(e.values(0), e.values(1));
    EXPECT_LE(e.values(1), e.values(2));
    // Backward stable solver: residuals are a few eps * ||M||.
    EXPECT_LT((e.vectors.transpose() * e.vectors - Eigen::Matrix3d::Identity()).norm(), 1e-13);
    for (int k = 0; k < 3; ++k)
      EXPECT_LT((m * e.vectors.col(k) - e.values(k) * e.vectors.col(k)).norm(), 1e-13 * scale);
    EXPECT_LT((e.vectors * e.values.asDiagonal() * e.vectors.transpose() - m).norm(), 1e-13 * scale);
    EXPECT_NEAR(e.values.sum(), m.trace(), 1e-13 * scale);
  }
}

// Accuracy contract of the closed form (symmetric_eigen.h): an eigenvalue separated from the others by
// gap_k is accurate to ~eps ||M||^2 / gap_k (measured: 4.7e-11 at gap 1e-6 ||M||, 5e-13 at 1e-4),
// until the pair is treated as repeated (measured plateau 8e-9 ||M|| ~ sqrt(eps)); so
//   |lambda_k - exact| and ||M e_k - lambda_k e_k|| <= min(1e-15 ||M||^2/gap_k + 1e-14 ||M||, 1e-7 ||M||)
// and V^T V = I to the same bound with the smallest gap. An *isolated* eigenvector (gap >= 0.1 ||M||,
// e.g. the normal of a surface covariance whose tangential pair is nearly repeated) stays accurate
// to 1e-14 whatever the other two do -- that is what the surface relies on.
TEST(Eigen3, PrescribedSpectrumIncludingNearlyRepeated) {
  Rng rng(12);
  const Eigen::Vector3d spectra[] = {{1e-3, 1.0, 2.0},  {-1.0, -1.0 + 1e-9, 5.0}, {0.0, 0.0, 1.0},
                                     {1.0, 1.0, 1.0},   {-3.0, 0.5, 0.5 + 1e-7},  {1e-12, 1e-6, 1.0},
                                     {0.1, 1.0, 1.0 + 1e-5}, {0.1, 0.1 + 1e-4, 1.0}};
  auto bound = [](double scale, double gap) {
    return std::min(1e-15 * scale * scale / std::max(gap, 1e-300) + 1e-14 * scale, 1e-7 * scale);
  };
  for (const auto& lambda : spectra)
    for (int t = 0; t < 200; ++t) {
      const Eigen::Matrix3d R = randomRotation(rng);
      const Eigen::Matrix3d m = R * lambda.asDiagonal() * R.transpose();
      const double scale = lambda.cwiseAbs().maxCoeff();
      const pss::SymmetricEigen3 e = pss::eigenSymmetric3(m);
      double min_gap = 1e300;
      for (int k = 0; k < 3; ++k) {
        double gap = 1e300;
        for (int l = 0; l < 3; ++l)
          if (l != k) gap = std::min(gap, std::abs(lambda(k) - lambda(l)));
        min_gap = std::min(min_gap, gap);
        EXPECT_NEAR(e.values(k), lambda(k), bound(scale, gap)) << lambda.transpose();
        EXPECT_LT((m * e.vectors.col(k) - e.values(k) * e.vectors.col(k)).norm(), bound(scale, gap))
            << lambda.transpose();
        if (gap >= 0.1 * scale) {
          const Eigen::Vector3d v = e.vectors.col(k).dot(R.col(k)) < 0 ? Eigen::Vector3d(-e.vectors.col(k))
                                                                        : Eigen::Vector3d(e.vectors.col(k));
          EXPECT_LT((v - R.col(k)).norm(), 1e-14) << "isolated eigenvector " << k << " of " << lambda.transpose();
        }
      }
      EXPECT_LT((e.vectors.transpose() * e.vectors - Eigen::Matrix3d::Identity()).norm(), bound(1.0, min_gap / scale))
          << lambda.transpose();
    }
}

TEST(Eigen3, OnlyLowerTriangleIsRead) {
  Rng rng(13);
  Eigen::Matrix3d m = randomSymmetric(rng, Eigen::Vector3d(0.1, 0.7, 1.9));
  const pss::SymmetricEigen3 ref = pss::eigenSymmetric3(m);
  m(0, 1) = m(0, 2) = m(1, 2) = 1e3;  // garbage in the strict upper triangle
  const pss::SymmetricEigen3 e = pss::eigenSymmetric3(m);
  EXPECT_LT((e.values - ref.values).norm(), 1e-14);
}

// de_k/dt of eig(M + t dM) against central differences, sign-aligned with e_k(0).
// Eigenvalues are spread by gaps >= 0.3 so the eigenvectors are Lipschitz with constant
// ||dM|| / gap; with step t = 1e-6 the truncation error is O(t^2 ||dM||^3 / gap^3) ~ 1e-10 and
// rounding O(eps / t) ~ 1e-10, so 1e-7 relative to ||dM|| / gap is a safe bound.
TEST(Eigen3, EigenvectorDerivativeMatchesFiniteDifferences) {
  Rng rng(14);
  const double t = 1e-6;
  for (int trial = 0; trial < 500; ++trial) {
    const double l0 = rng.uniform(-1, 1);
    const double l1 = l0 + rng.uniform(0.3, 1.0);
    const double l2 = l1 + rng.uniform(0.3, 1.0);
    const Eigen::Matrix3d m = randomSymmetric(rng, Eigen::Vector3d(l0, l1, l2));
    const Eigen::Matrix3d dm = randomSymmetric(rng);
    const pss::SymmetricEigen3 e = pss::eigenSymmetric3(m);
    const pss::SymmetricEigen3 ep = pss::eigenSymmetric3(m + t * dm);
    const pss::SymmetricEigen3 em = pss::eigenSymmetric3(m - t * dm);
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d vp = ep.vectors.col(k), vm = em.vectors.col(k);
      if (vp.dot(e.vectors.col(k)) < 0) vp = -vp;
      if (vm.dot(e.vectors.col(k)) < 0) vm = -vm;
      const Eigen::Vector3d fd = (vp - vm) / (2 * t);
      const Eigen::Vector3d an = pss::eigenvectorDerivative(e, k, dm);
      const double bound = 1e-7 * dm.norm() / 0.3;
      EXPECT_LT((an - fd).norm(), bound) << "trial " << trial << " k " << k;
      // The derivative of a unit vector is orthogonal to it.
      EXPECT_NEAR(an.dot(e.vectors.col(k)), 0.0, 1e-13 * an.norm() + 1e-15);
    }
  }
}

// A perturbation that commutes with M (same eigenvectors) does not move them.
TEST(Eigen3, EigenvectorDerivativeZeroForCommutingPerturbation) {
  Rng rng(15);
  const Eigen::Matrix3d R = randomRotation(rng);
  const Eigen::Matrix3d m = R * Eigen::Vector3d(1, 2, 4).asDiagonal() * R.transpose();
  const Eigen::Matrix3d dm = R * Eigen::Vector3d(0.3, -0.2, 0.7).asDiagonal() * R.transpose();
  const pss::SymmetricEigen3 e = pss::eigenSymmetric3(m);
  for (int k = 0; k < 3; ++k) EXPECT_LT(pss::eigenvectorDerivative(e, k, dm).norm(), 1e-14);
}

TEST(Eigen3, SmallestEigenpairMatchesFullDecomposition) {
  // Surface-like spectra (one small eigenvalue, the other two close or far apart), planes
  // (exact zero), and general PSD matrices; against the iterative full decomposition.
  Rng rng(21);
  int accepted = 0;
  for (int t = 0; t < 3000; ++t) {
    const Eigen::Matrix3d R = randomRotation(rng);
    const double l0 = t % 3 == 0 ? 0.0 : std::pow(10.0, rng.uniform(-8, 0));
    const double l1 = l0 + std::pow(10.0, rng.uniform(-3, 0)), l2 = l1 + rng.uniform(0, 1);
    const double scale = std::pow(10.0, rng.uniform(-6, 6));
    const Eigen::Matrix3d m = scale * (R * Eigen::Vector3d(l0, l1, l2).asDiagonal() * R.transpose());
    double a = 0, b = 0;
    Eigen::Vector3d v;
    if (!pss::smallestEigenpair(m, a, b, v)) continue;
    ++accepted;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> ref(m);
    const double tr = m.trace();
    // The polynomial's slope at the root is ~ gap * tr^2 and its rounding ~ eps tr^3, so the
    // root is accurate to ~ eps tr / gap (relative gap), like any method without iteration
    // on the matrix itself; 20 eps of headroom.
    const double gap = (ref.eigenvalues()(1) - ref.eigenvalues()(0)) / tr;
    const double tol = 20 * 2.2e-16 * tr / gap;
    EXPECT_NEAR(a, ref.eigenvalues()(0), tol) << "gap " << gap;
    EXPECT_NEAR(b, ref.eigenvalues()(1), 1e-9 * tr);
    EXPECT_NEAR(v.norm(), 1.0, 1e-14);
    EXPECT_LT((m * v - a * v).norm(), tol) << "gap " << gap;
    EXPECT_GT(std::abs(v.dot(ref.eigenvectors().col(0))), 1.0 - 1e-10) << "gap " << gap;
  }
  EXPECT_GT(accepted, 2900);
  // A repeated smallest eigenvalue has no unique eigenvector: refused, not guessed.
  double a, b;
  Eigen::Vector3d v;
  EXPECT_FALSE(pss::smallestEigenpair(Eigen::Vector3d(1, 1, 2).asDiagonal().toDenseMatrix(), a, b, v));
  EXPECT_FALSE(pss::smallestEigenpair(Eigen::Matrix3d::Zero(), a, b, v));
}

TEST(Eigen3, OrthonormalFrame) {
  Rng rng(16);
  std::vector<Eigen::Vector3d> normals = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                          Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitZ(),
                                          Eigen::Vector3d(1, 1, 1).normalized(),
                                          Eigen::Vector3d(1e-12, 0, 1).normalized()};
  for (int i = 0; i < 1000; ++i) normals.push_back(Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized());
  for (const auto& n : normals) {
    Eigen::Vector3d t1, t2;
    pss::orthonormalFrame(n, t1, t2);
    EXPECT_NEAR(t1.norm(), 1.0, 1e-15);
    EXPECT_NEAR(t2.norm(), 1.0, 1e-15);
    EXPECT_NEAR(t1.dot(n), 0.0, 1e-15);
    EXPECT_NEAR(t2.dot(n), 0.0, 1e-15);
    EXPECT_NEAR(t1.dot(t2), 0.0, 1e-15);
    // Right-handed: t1 x t2 = n.
    EXPECT_LT((t1.cross(t2) - n).norm(), 1e-15 * 4);
  }
}

}  // namespace
