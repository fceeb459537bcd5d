#pragma once
// Internal: the weighted sums of one evaluation, as a branch-free SIMD loop over a gathered
// neighbourhood (structure of arrays). Compiled twice, generic and AVX2+FMA, and picked at
// run time; each build is deterministic (a fixed lane split), whatever the thread count.
#include <cstddef>

namespace pss {
namespace detail {

/** Neighbourhood arrays (positions in local coordinates, not relative to any centre). */
struct NeighborView {
  int n = 0;
  const double *px = nullptr, *py = nullptr, *pz = nullptr;
  const double *nx = nullptr, *ny = nullptr, *nz = nullptr;
  const double *ir2 = nullptr, *ir = nullptr, *rad = nullptr;  ///< PerPoint: 1/h^2, 1/h; radius
  const double* m[9] = {};                                      ///< Ellipsoid: M_i entries, row-major
  double global_ir2 = 0.0;                                      ///< Global: 1/h^2
};

/** The view of a gathered neighbourhood (PointSetSurface::Neighborhood::Arrays) for the loops
 *  below, with the surface's global 1/h^2. */
template <typename Arrays>
NeighborView viewOf(const Arrays& g, double global_ir2) {
  NeighborView v;
  v.n = g.size;
  v.px = g.px, v.py = g.py, v.pz = g.pz;
  v.nx = g.nx, v.ny = g.ny, v.nz = g.nz;
  v.rad = g.radius;
  v.ir2 = g.inv_radius2, v.ir = g.inv_radius;
  for (int j = 0; j < 9; ++j) v.m[j] = g.inverse_transform[j];
  v.global_ir2 = global_ir2;
  return v;
}

/** The weighted sums of math.md section 2, relative to x (d_i = p_i - x). */
struct LocalSums {
  double W = 0, count = 0, Hs = 0;
  double S[3] = {}, O[3] = {}, Ns[3] = {};
  double C2[6] = {}, NN[6] = {};  ///< symmetric xx xy xz yy yz zz
};

/** What the gradient pass needs of the frame found by the value pass. With
 *  u_i = un n_i + (1 - un)(d_i - shift c), alpha_i = a1 + (1 - a1) u_i.n, beta_k = u_i.e_k,
 *  it sums G = sum grad w_i, T = sum grad w_i (d_i.n), P_k = sum grad w_i alpha_i beta_k:
 *  exactly the contractions e_l^T (d_j M) e_k of the eigenvector derivative (math.md 5). */
struct GradientFrame {
  double c[3] = {}, n[3] = {}, e1[3] = {}, e2[3] = {};
  double un = 0.0, shift = 0.0, a1 = 0.0;
};

struct GradientSums {
  double G[3] = {}, T[3] = {}, P1[3] = {}, P2[3] = {};
};

/** The frame of the bias pass (math.md 2b): the centroid c (relative to x), the frame normal n
 *  and two tangents. With d_i = p_i - x - c, u = (d.e1, d.e2), z = d.n it sums the weighted
 *  moments of a height fit z = a + b.u + u^T S u / 2 and, with sample normals m_i (turned to
 *  face n; those more than ~70 degrees off are left out), of a slope fit
 *  -(m.e1, m.e2) / m.n = b + S u. */
struct QuadricFrame {
  double c[3] = {}, n[3] = {}, e1[3] = {}, e2[3] = {};
};

struct QuadricSums {
  double W = 0;
  /// sum w u1^i u2^j for i + j in 1..4: u1 u2 | u1^2 u1u2 u2^2 | u1^3 u1^2u2 u1u2^2 u2^3 | u1^4 u1^3u2 u1^2u2^2 u1u2^3 u2^4
  double U[14] = {};
  /// sum w z, sum w z u1, z u2, z u1^2, z u1u2, z u2^2
  double Z[6] = {};
  /// slope fit: sum w', w'u1, w'u2, w'u1^2, w'u1u2, w'u2^2; sum w'g1, w'g2, w'g1u1, w'g1u2, w'g2u1, w'g2u2
  double NW[6] = {}, NG[6] = {};
};

enum : int { kGlobal = 0, kPerPoint = 1, kEllipsoid = 2 };
enum : int { kPoly4 = 0, kWendland = 1, kGaussian = 2 };

using AccumulateFn = void (*)(const NeighborView&, double, double, double, LocalSums&);
using GradientFn = void (*)(const NeighborView&, double, double, double, const GradientFrame&, GradientSums&);
using QuadricFn = void (*)(const NeighborView&, double, double, double, const QuadricFrame&, QuadricSums&);

/** The accumulation functions for a kernel, support mode and normals. */
struct Accumulators {
  AccumulateFn value = nullptr;
  GradientFn gradient = nullptr;
  QuadricFn quadric = nullptr;
};
Accumulators accumulatorsGeneric(int kernel, int mode, bool normals);
Accumulators accumulatorsAvx2(int kernel, int mode, bool normals);

}  // namespace detail
}  // namespace pss
