#pragma once
/** \file scale_selection.h
 *  \brief Per-sample support radii chosen from the data (math.md section 2b [recon]): the
 *  radius that balances the variance of the weighted centroid (noise, falling with the number
 *  of samples in the support) against its smoothing bias (rising with h^2 kappa).
 *
 *  For every sample, from its K nearest neighbours:
 *  - the noise sigma is the residual of a least-squares quadric height field over the nearest
 *    noise_neighbors (the quadric takes the curvature out of the residual);
 *  - the curvature kappa^2 = (k1^2 + k2^2) / 2 comes from the same quadric over all K, less
 *    the part the noise puts into its coefficients (sigma^2 times their least-squares
 *    variance), so that a noisy plane is not taken for a curved surface;
 *  - the density rho = K / (pi d_K^2).
 *  With the kernel's second moment m2 = 2 a h^2 and variance factor c = E[w^2] / E[w]^2 over a
 *  disc, the mean squared error of the centroid's normal coordinate is
 *  (gamma a kappa h^2)^2 + c sigma^2 / (pi rho h^2), least at
 *  h* = (c sigma^2 / (2 pi rho gamma^2 a^2 kappa^2))^(1/6).
 *  sigma^2, the signed kappa^2 and rho are averaged over the noise neighbourhood before h* is
 *  taken (so that the noise of a flat region averages out instead of being clipped to a
 *  positive curvature); the h* are clamped to [min_scale d_min_neighbors, max_scale d_K] and
 *  limited in their rate of change between neighbours (h_i <= h_j + L ||p_i - p_j||, the
 *  lower clamp kept).
 *
 *  \code
 *  pss::ScaleSelectionOptions o;           // the defaults of the tools
 *  pss::ScaleSelection s = pss::selectScales(positions, o);
 *  // s.radii[i]: the support radius of sample i; s.noise[i], s.curvature[i]: the estimates
 *  \endcode
 *  Cost: one K-nearest-neighbour graph and two small least-squares fits per sample, O(N K)
 *  and parallel; the radii do not depend on the thread count.
 */
#include <pss/common/weight_kernels.h>

#include <Eigen/Core>

#include <string>
#include <vector>

namespace pss {

/** \brief Options of selectScales. Every default is the one written here. */
struct ScaleSelectionOptions {
  int neighbors = 64;        ///< K: the neighbourhood of the curvature fit and the largest support (>= 12)
  int noise_neighbors = 24;  ///< the neighbourhood of the noise fit (>= 8, <= neighbors)
  int min_neighbors = 10;    ///< the smallest support: min_scale x the distance to this neighbour (>= 3, <= neighbors)
  double min_scale = 1.5;    ///< see min_neighbors (> 0)
  double max_scale = 2.0;    ///< the largest support: max_scale x the distance to the K-th neighbour (>= min_scale)
  /** gamma: the part of the smoothing bias left after the surface's own correction, in (0, 1];
   *  smaller values give larger supports where the surface bends. 0 = automatic: 1 (nothing
   *  corrected) in selectScales and for surfaces without bias correction,
   *  kCorrectedResidualBias where PSSProjection corrects the bias. */
  double residual_bias = 0.0;
  double lipschitz = 1.0;  ///< L of the rate limit between neighbours (> 0)
  /** tau: h_i <= tau / kappa_i (kappa of the curvature fit), before the rate limit; 0 = no
   *  limit [recon]. Where the radius of curvature nears the support the quadratic model of
   *  the bias and of its correction fails, and thin parts and close sheets enter the support
   *  (math.md 2b; pss_bench fidelity: 0.3 lowered the denoising error by 9 % on man and 9 % on
   *  mannequin-devil, with true normals). */
  double max_scale_curvature = 0.3;
  Kernel kernel = Kernel::Poly4;  ///< the weight profile the radii are for (its moments enter h*)
};

/** \brief The fewest points selectScales takes. */
constexpr int kScaleSelectionMinPoints = 13;


/** \brief gamma of bias-corrected projections (PSSProjection's default) [recon]. With the
 *  correction of math.md 2b (II from the sample normals or the field, the higher-order factor)
 *  and the h kappa limit (ScaleSelectionOptions::max_scale_curvature 0.3), gamma 0.5 / 0.3 /
 *  0.2 gave 1.88 / 1.87 / 1.90e-4 on man with true normals, 2.37 / 2.36 / 2.42e-4 without, and
 *  9.64 / 9.07 / 8.77e-3 on mannequin-devil with normals (pss_bench fidelity); without the
 *  limit 0.5 was best and 0.15 was 30 % worse (larger supports reach thin parts). On the
 *  analytic sphere and torus, where the correction is exact, smaller gammas do better still. */
constexpr double kCorrectedResidualBias = 0.3;

/** \brief The result of selectScales: one entry per position. */
struct ScaleSelection {
  std::vector<double> radii;      ///< the chosen support radius h_i
  std::vector<double> noise;      ///< sigma_i, the noise estimate (same units as the positions; averaged)
  std::vector<double> curvature;  ///< kappa_i = sqrt((k1^2 + k2^2) / 2), noise part removed (>= 0; averaged)
  std::vector<double> optimal;    ///< h*_i before the clamps and the rate limit (inf where kappa = 0, NaN without estimate)
  double median = 0.0, min = 0.0, max = 0.0;  ///< of radii
};

/** \brief Moments of a weight profile over a disc of radius 1 (area-uniform samples):
 *  second_moment_per_axis = a = E[w r^2] / (2 E[w]) and variance_factor = c = E[w^2] / E[w]^2. */
struct KernelMoments {
  double second_moment_per_axis = 0.0;
  double variance_factor = 0.0;
};
/** \brief The moments of \a kernel (numerical quadrature; poly4: a = 1/12, c = 25/9). */
KernelMoments kernelDiscMoments(Kernel kernel);

/** \brief The support radii of \a positions chosen from the data (see the file comment).
 *  Positions should be near the origin for precision (callers subtract a sample).
 *  \param[in] threads  OpenMP threads, 0 = all (OMP_NUM_THREADS honoured)
 *  \param[in] caller   the function named at the start of error messages
 *  \throws InvalidInputError on invalid options, or fewer than neighbors + 1 positions when
 *  that is below 13 (K shrinks to the number of positions - 1 otherwise) */
ScaleSelection selectScales(const std::vector<Eigen::Vector3d>& positions, const ScaleSelectionOptions& options,
                            int threads = 0, const std::string& caller = "pss::selectScales");

/** \brief The median sample spacing of \a positions: the median distance to the 8th neighbour
 *  times sqrt(pi / 8) (for a uniform sampling of density rho, pi d_8^2 rho ~ 8, so this is
 *  ~1 / sqrt(rho), the spacing of a square grid of that density). 0 for fewer than 9 positions.
 *  Parallel; the result does not depend on \a threads (0 = all). */
double medianSampleSpacing(const std::vector<Eigen::Vector3d>& positions, int threads = 0);

}  // namespace pss
