#pragma once
/** \file weight_kernels.h
 *  \brief Weight profiles theta(r) of the point set surface (seed 8.1, math.md section 1).
 *
 *  Every profile is compactly supported on the normalised distance r in [0, 1): a sample
 *  contributes only where r = ||H_i^{-1}(x - p_i)|| < 1 (spherical: r = ||x - p_i|| / h_i).
 *  The hot path works with s = r^2 to avoid square roots; gradients need theta'(r) / r, which
 *  is smooth at r = 0 for every profile here. All functions are branch-light inlines.
 */
#include <cmath>
#include <string>

// Kernels are inlined into loops built for several instruction sets; forcing the inlining
// keeps an out-of-line copy compiled for one set from being linked into another.
#if defined(__GNUC__)
#define PSS_KERNEL_INLINE inline __attribute__((always_inline))
#else
#define PSS_KERNEL_INLINE inline
#endif

namespace pss {

/** \brief The available profiles. */
enum class Kernel {
  Poly4,     ///< (1 - r^2)^4, C^3 at r = 1; the default (a polynomial Gaussian, seed 8.1)
  Wendland,  ///< (1 - r)^4 (4 r + 1), Wendland's C^2 function
  Gaussian   ///< exp(-9 r^2) truncated at r = 1 and shifted to vanish there (C^0 at r = 1)
};

/** \brief (1 - r^2)^4. */
struct Poly4Kernel {
  static PSS_KERNEL_INLINE double value(double s) {
    const double t = 1.0 - s;
    const double t2 = t * t;
    return t2 * t2;
  }
  /** theta'(r) / r as a function of s = r^2. */
  static PSS_KERNEL_INLINE double derivativeOverR(double s) {
    const double t = 1.0 - s;
    return -8.0 * t * t * t;
  }
  static PSS_KERNEL_INLINE double derivative(double r) { return r * derivativeOverR(r * r); }
  static PSS_KERNEL_INLINE double secondDerivative(double r) {
    const double t = 1.0 - r * r;
    return -8.0 * t * t * t + 48.0 * r * r * t * t;
  }
};

/** \brief Wendland's (1 - r)^4 (4 r + 1). */
struct WendlandKernel {
  static PSS_KERNEL_INLINE double value(double s) {
    const double r = std::sqrt(s);
    const double t = 1.0 - r;
    const double t2 = t * t;
    return t2 * t2 * (4.0 * r + 1.0);
  }
  static PSS_KERNEL_INLINE double derivativeOverR(double s) {
    const double t = 1.0 - std::sqrt(s);
    return -20.0 * t * t * t;
  }
  static PSS_KERNEL_INLINE double derivative(double r) { return r * derivativeOverR(r * r); }
  static PSS_KERNEL_INLINE double secondDerivative(double r) {
    const double t = 1.0 - r;
    return 20.0 * t * t * (4.0 * r - 1.0);
  }
};

/** \brief exp(-9 r^2), shifted and rescaled so that theta(0) = 1 and theta(1) = 0. */
struct GaussianKernel {
  static constexpr double kAlpha = 9.0;  ///< 1/sigma^2 in units of the support radius
  static PSS_KERNEL_INLINE double offset() { return std::exp(-kAlpha); }
  static PSS_KERNEL_INLINE double scale() { return 1.0 / (1.0 - std::exp(-kAlpha)); }
  static PSS_KERNEL_INLINE double value(double s) { return (std::exp(-kAlpha * s) - offset()) * scale(); }
  static PSS_KERNEL_INLINE double derivativeOverR(double s) { return -2.0 * kAlpha * std::exp(-kAlpha * s) * scale(); }
  static PSS_KERNEL_INLINE double derivative(double r) { return r * derivativeOverR(r * r); }
  static PSS_KERNEL_INLINE double secondDerivative(double r) {
    return (-2.0 * kAlpha + 4.0 * kAlpha * kAlpha * r * r) * std::exp(-kAlpha * r * r) * scale();
  }
};

/** \brief Runtime-selected profile. Use the static kernels above inside hot loops and
 *  dispatch once per query (see visitKernel). Values are 0 for r >= 1. */
class WeightKernel {
public:
  explicit WeightKernel(Kernel kind = Kernel::Poly4) : kind_(kind) {}
  Kernel kind() const { return kind_; }

  /** theta(r) */
  double value(double r) const;
  /** d theta / d r */
  double derivative(double r) const;
  /** d^2 theta / d r^2 */
  double secondDerivative(double r) const;

  /** \brief Off-center value ||c'|| at a straight boundary, on the last sample row, for a
   *  dense uniform sampling (math.md section 6, tau_0). Using eps = 1 - tau_0 in eq. 8.10
   *  puts the boundary of an open surface on its last sample row. */
  double boundaryOffCenter() const;

private:
  Kernel kind_;
};

/** \brief Calls f(KernelStruct{}) with the static kernel type of \a kind. */
template <typename F>
decltype(auto) visitKernel(Kernel kind, F&& f) {
  switch (kind) {
    case Kernel::Wendland: return f(WendlandKernel{});
    case Kernel::Gaussian: return f(GaussianKernel{});
    case Kernel::Poly4:
    default: return f(Poly4Kernel{});
  }
}

/** \brief Parses "poly4", "wendland" or "gaussian"; throws InvalidInputError otherwise. */
Kernel kernelFromString(const std::string& name);
/** \brief The name parsed by kernelFromString. */
const char* toString(Kernel kind);

}  // namespace pss
