#pragma once
/** \file covariance_ellipsoid_options.h
 *  \brief Options of the covariance ellipsoid estimation (seed 8.3.1, math.md section 7); the
 *  equations they tune are in covariance_ellipsoid.h. */
namespace pss {

/** \brief Options of the covariance ellipsoid estimation. */
struct CovarianceEllipsoidOptions {
  double normal_axis_ratio = 0.5;  ///< eta: a3 >= eta * a2 (smaller = flatter ellipsoids; 0 disables)
  double sagitta_factor = 2.0;     ///< a3 >= sagitta_factor * sagitta of the tangential ellipse (0 disables)
  double sphere_ratio = 0.9;       ///< a2 / a1 >= this: replaced by a sphere of radius a1 (> 1 never)
  double scale = 1.0;              ///< global overlap scale s >= 1 applied to every half-axis
  /** Least fraction of N_i inside E_i: where eq. 8.14 covers less, all three half-axes are
   *  enlarged by the smallest common factor that reaches it (0 disables). Eq. 8.13 is derived
   *  in one dimension (gamma_inf = 1/3); on a surface the neighbours fill a disc (lambda = r^2/4),
   *  so eq. 8.14 alone covers only about half of N_i (measured: 0.51 on a plane grid, 0.48 on
   *  cylinder rings) and neighbouring supports barely overlap. */
  double min_coverage = 0.8;
  bool symmetrize = true;          ///< N_i = kNN(i) union { j : i in kNN(j) } (seed 8.3.1)
  /** Sector neighbourhood [recon] (0 = off, the seed's estimation; else >= 3): Sigma_i of
   *  eq. 8.11 over the sector_count nearest of N_i in each of this many equal angular sectors
   *  of the tangent plane (the plane of Sigma over all of N_i), instead of over all of N_i.
   *  kNN sets are balls: on a sampling denser in one direction than in the other they hold
   *  mostly the dense direction's points, so their covariance is long along the dense one (or
   *  degenerate when no other row is reached). The sector set holds the nearest neighbours in
   *  every direction, so the ellipse spans the local spacing in each: long where the samples
   *  are sparse, short where they are dense, which is the compact representation of seed 8.2
   *  (a cylinder from rings far apart, Fig. 8.8). min_coverage then applies to the sector set.
   *  8 sectors of 2 suit grids and scans. */
  int sectors = 0;
  int sector_count = 2;            ///< neighbours kept per sector (>= 1)
  bool orient = true;              ///< without input normals: consistent orientation by MST propagation
  int threads = 0;                 ///< OpenMP threads, 0 = all (results do not depend on it)
};

}  // namespace pss
