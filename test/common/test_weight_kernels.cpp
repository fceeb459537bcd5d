// Tests of pss/common/weight_kernels.h: profile values, derivatives, support end, tau_0.
#include <pss/common/exceptions.h>
#include <pss/common/weight_kernels.h>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

namespace {

using pss::Kernel;
using pss::WeightKernel;

const std::vector<Kernel> kAllKernels = {Kernel::Poly4, Kernel::Wendland, Kernel::Gaussian};

// Closed forms of math.md section 1, in the normalised distance r (support r < 1).
double referenceValue(Kernel k, double r) {
  if (r >= 1.0) return 0.0;
  switch (k) {
    case Kernel::Poly4: return std::pow(1.0 - r * r, 4);
    case Kernel::Wendland: return std::pow(1.0 - r, 4) * (4.0 * r + 1.0);
    case Kernel::Gaussian: return (std::exp(-9.0 * r * r) - std::exp(-9.0)) / (1.0 - std::exp(-9.0));
  }
  return NAN;
}

TEST(WeightKernels, ValuesMatchClosedForms) {
  for (Kernel k : kAllKernels) {
    const WeightKernel w(k);
    EXPECT_EQ(w.kind(), k);
    for (int i = 0; i <= 1000; ++i) {
      const double r = 1.2 * i / 1000.0;
      // Both sides are a handful of flops: agreement to a few ulps of 1.
      EXPECT_NEAR(w.value(r), referenceValue(k, r), 1e-14) << pss::toString(k) << " r=" << r;
    }
  }
}

TEST(WeightKernels, NormalisedAndCompact) {
  for (Kernel k : kAllKernels) {
    const WeightKernel w(k);
    EXPECT_DOUBLE_EQ(w.value(0.0), 1.0) << pss::toString(k);
    // theta(1) = 0: the support is exactly r < 1 (no jump in the value at the support edge).
    EXPECT_EQ(w.value(1.0), 0.0) << pss::toString(k);
    EXPECT_EQ(w.value(1.5), 0.0) << pss::toString(k);
    EXPECT_EQ(w.derivative(1.0), 0.0) << pss::toString(k);
    EXPECT_EQ(w.secondDerivative(2.0), 0.0) << pss::toString(k);
    // The limit r -> 1^- of the value is 0 as well (continuity).
    EXPECT_LT(w.value(1.0 - 1e-9), 1e-7) << pss::toString(k);
  }
}

TEST(WeightKernels, MonotonicallyDecreasing) {
  for (Kernel k : kAllKernels) {
    const WeightKernel w(k);
    double prev = w.value(0.0);
    for (int i = 1; i < 1000; ++i) {
      const double r = i / 1000.0;
      const double v = w.value(r);
      EXPECT_LT(v, prev) << pss::toString(k) << " r=" << r;
      EXPECT_GT(v, 0.0);
      EXPECT_LE(w.derivative(r), 0.0);
      prev = v;
    }
  }
}

// Central differences: error = theta'''(r) d^2 / 6 + O(eps / d). With d = 1e-5 and
// |theta'''| < 2000 for all profiles (Gaussian: 9^1.5 * O(10)), the truncation error is below
// 4e-8 and the rounding error below 1e-16 / 1e-5 = 1e-11; 1e-6 leaves a safe margin (the
// same bound, relative to max(1, |theta''|), for theta'' from differences of theta').
TEST(WeightKernels, DerivativesMatchFiniteDifferences) {
  const double d = 1e-5;
  for (Kernel k : kAllKernels) {
    const WeightKernel w(k);
    for (int i = 1; i < 200; ++i) {
      const double r = 0.995 * i / 200.0;
      if (r + d >= 1.0) continue;
      const double fd1 = (w.value(r + d) - w.value(r - d)) / (2 * d);
      const double fd2 = (w.derivative(r + d) - w.derivative(r - d)) / (2 * d);
      const double scale2 = std::max(1.0, std::abs(w.secondDerivative(r)));
      EXPECT_NEAR(w.derivative(r), fd1, 1e-6) << pss::toString(k) << " r=" << r;
      EXPECT_NEAR(w.secondDerivative(r), fd2, 1e-6 * scale2) << pss::toString(k) << " r=" << r;
    }
  }
}

// The static kernels work in s = r^2; derivativeOverR(s) must equal theta'(r) / r, and the
// runtime class must agree with the static structs (the hot path uses the structs).
TEST(WeightKernels, StaticKernelsConsistent) {
  for (Kernel k : kAllKernels) {
    const WeightKernel w(k);
    for (int i = 1; i < 100; ++i) {
      const double r = i / 100.0;
      const double s = r * r;
      pss::visitKernel(k, [&](auto kern) {
        EXPECT_NEAR(kern.value(s), w.value(r), 1e-15);
        EXPECT_NEAR(kern.derivativeOverR(s) * r, w.derivative(r), 1e-13);
        EXPECT_NEAR(kern.derivative(r), w.derivative(r), 1e-13);
        EXPECT_NEAR(kern.secondDerivative(r), w.secondDerivative(r), 1e-12);
        return 0;
      });
    }
    // theta'(r)/r is finite at r = 0 (gradients of samples at the query point).
    pss::visitKernel(k, [&](auto kern) {
      EXPECT_TRUE(std::isfinite(kern.derivativeOverR(0.0)));
      return 0;
    });
  }
}

// Poly4 derivatives in s = r^2, math.md section 1: phi(s) = (1-s)^4, phi' = -4 (1-s)^3,
// phi'' = 12 (1-s)^2, so theta'(r) = 2 r phi'(s) and theta''(r) = 2 phi' + 4 r^2 phi''.
TEST(WeightKernels, Poly4MatchesSpecDerivatives) {
  const WeightKernel w(Kernel::Poly4);
  for (int i = 0; i < 100; ++i) {
    const double r = i / 100.0, s = r * r;
    const double p1 = -4 * std::pow(1 - s, 3), p2 = 12 * std::pow(1 - s, 2);
    EXPECT_NEAR(w.derivative(r), 2 * r * p1, 1e-13);
    EXPECT_NEAR(w.secondDerivative(r), 2 * p1 + 4 * s * p2, 1e-12);
  }
}

// Poly4 is C^3 at r = 1 (math.md section 1): with r = 1 - e, 1 - r^2 = 2e - e^2, so
// theta ~ 16 e^4, theta' ~ -64 e^3, theta'' ~ 192 e^2 -> all vanish at the support edge with
// these orders; the relative corrections are O(e) (at most 3.4 e here; bound 5 e).
TEST(WeightKernels, Poly4SmoothAtSupportEdge) {
  const WeightKernel w(Kernel::Poly4);
  for (double e : {1e-2, 1e-3, 1e-4}) {
    const double r = 1.0 - e;
    EXPECT_NEAR(w.value(r) / std::pow(e, 4), 16.0, 16.0 * 5 * e);
    EXPECT_NEAR(w.derivative(r) / std::pow(e, 3), -64.0, 64.0 * 5 * e);
    EXPECT_NEAR(w.secondDerivative(r) / std::pow(e, 2), 192.0, 192.0 * 5 * e);
  }
}

// tau_0 = E_w|y| on a half-plane boundary (math.md section 6):
//   tau_0 = int_0^pi int_0^1 theta(r) r sin(phi) r dr dphi / int_0^pi int_0^1 theta(r) r dr dphi
//         = 2 int theta r^2 dr / (pi int theta r dr).
// Poly4: int (1-r^2)^4 r dr = 1/10, int (1-r^2)^4 r^2 dr = B(3/2,5)/2 = 384/10395, so
// tau_0 = 7680 / (10395 pi) = 0.235173 (math.md section 6, table: 0.235). The library integrates
// numerically to 1e-4 (its doc), which is the tolerance.
TEST(WeightKernels, BoundaryOffCenterPoly4) {
  const double exact = 7680.0 / (10395.0 * M_PI);
  EXPECT_NEAR(exact, 0.235, 5e-4);  // the spec's rounded value
  EXPECT_NEAR(WeightKernel(Kernel::Poly4).boundaryOffCenter(), exact, 1e-4);
}

// Other profiles against an independent Simpson quadrature of the same integrals (1e-4).
TEST(WeightKernels, BoundaryOffCenterAllKernels) {
  for (Kernel k : kAllKernels) {
    const int n = 20000;  // even
    double num = 0, den = 0;
    for (int i = 0; i <= n; ++i) {
      const double r = double(i) / n;
      const double c = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
      num += c * referenceValue(k, r) * r * r;
      den += c * referenceValue(k, r) * r;
    }
    const double tau = 2.0 * num / (M_PI * den);
    EXPECT_NEAR(WeightKernel(k).boundaryOffCenter(), tau, 1e-4) << pss::toString(k);
    EXPECT_GT(tau, 0.0);
    EXPECT_LT(tau, 1.0);
  }
}

TEST(WeightKernels, NamesRoundTrip) {
  for (Kernel k : kAllKernels) EXPECT_EQ(pss::kernelFromString(pss::toString(k)), k);
  EXPECT_EQ(pss::kernelFromString("POLY4"), Kernel::Poly4);
  try {
    pss::kernelFromString("cubic");
    FAIL() << "no exception";
  } catch (const pss::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("cubic"), std::string::npos) << e.what();
  }
}

}  // namespace
