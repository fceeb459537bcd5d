#pragma once
// Internal: body of the accumulation loops; included by accumulate_generic.cpp and
// accumulate_avx2.cpp with PSS_ACC_NAME set to the dispatcher's name.
#include "accumulate.h"

#include <pss/common/weight_kernels.h>

#include <algorithm>

namespace pss {
namespace detail {
namespace PSS_ACC_NS {

// Value-only sums: a separate loop with a short reduction list keeps every accumulator in
// a register (the gradient loop below needs about eighty).
template <typename K, int Mode, bool Normals>
void accumulateValue(const NeighborView& v, double x, double y, double z, LocalSums& out) {
  double W = 0, cnt = 0, Hs = 0;
  double Sx = 0, Sy = 0, Sz = 0, Ox = 0, Oy = 0, Oz = 0, Nx = 0, Ny = 0, Nz = 0;
  double Cxx = 0, Cxy = 0, Cxz = 0, Cyy = 0, Cyz = 0, Czz = 0;
  double Mxx = 0, Mxy = 0, Mxz = 0, Myy = 0, Myz = 0, Mzz = 0;
  const int n = v.n;
  const double gir2 = v.global_ir2;
  const double *px = v.px, *py = v.py, *pz = v.pz;
#pragma omp simd PSS_ACC_SIMDLEN reduction(+ : W, cnt, Hs, Sx, Sy, Sz, Ox, Oy, Oz, Nx, Ny, Nz, Cxx, Cxy, Cxz, Cyy, \
                                           Cyz, Czz, Mxx, Mxy, Mxz, Myy, Myz, Mzz)
  for (int k = 0; k < n; ++k) {
    const double dx = px[k] - x, dy = py[k] - y, dz = pz[k] - z;
    double s, mx = 0, my = 0, mz = 0;
    if (Mode == kEllipsoid) {
      mx = v.m[0][k] * dx + v.m[1][k] * dy + v.m[2][k] * dz;
      my = v.m[3][k] * dx + v.m[4][k] * dy + v.m[5][k] * dz;
      mz = v.m[6][k] * dx + v.m[7][k] * dy + v.m[8][k] * dz;
      s = mx * mx + my * my + mz * mz;
    } else if (Mode == kPerPoint) {
      s = (dx * dx + dy * dy + dz * dz) * v.ir2[k];
      mx = dx * v.ir[k], my = dy * v.ir[k], mz = dz * v.ir[k];
    } else {
      s = (dx * dx + dy * dy + dz * dz) * gir2;
    }
    const double in = s < 1.0 ? 1.0 : 0.0;
    const double w = in * K::value(s < 1.0 ? s : 1.0);
    W += w;
    cnt += in;
    const double wx = w * dx, wy = w * dy, wz = w * dz;
    Sx += wx, Sy += wy, Sz += wz;
    Cxx += wx * dx, Cxy += wx * dy, Cxz += wx * dz, Cyy += wy * dy, Cyz += wy * dz, Czz += wz * dz;
    if (Mode != kGlobal) {
      Ox += w * mx, Oy += w * my, Oz += w * mz;
      Hs += w * v.rad[k];
    }
    if (Normals) {
      const double ux = v.nx[k], uy = v.ny[k], uz = v.nz[k];
      Nx += w * ux, Ny += w * uy, Nz += w * uz;
      Mxx += w * ux * ux, Mxy += w * ux * uy, Mxz += w * ux * uz;
      Myy += w * uy * uy, Myz += w * uy * uz, Mzz += w * uz * uz;
    }
  }
  out.W = W, out.count = cnt, out.Hs = Hs;
  out.S[0] = Sx, out.S[1] = Sy, out.S[2] = Sz;
  out.O[0] = Ox, out.O[1] = Oy, out.O[2] = Oz;
  out.Ns[0] = Nx, out.Ns[1] = Ny, out.Ns[2] = Nz;
  out.C2[0] = Cxx, out.C2[1] = Cxy, out.C2[2] = Cxz, out.C2[3] = Cyy, out.C2[4] = Cyz, out.C2[5] = Czz;
  out.NN[0] = Mxx, out.NN[1] = Mxy, out.NN[2] = Mxz, out.NN[3] = Myy, out.NN[4] = Myz, out.NN[5] = Mzz;
}

// Gradient pass: twelve accumulators (see GradientFrame), so it vectorises without spills.
template <typename K, int Mode, bool Normals>
void accumulateGradient(const NeighborView& v, double x, double y, double z, const GradientFrame& f,
                        GradientSums& out) {
  double Gx = 0, Gy = 0, Gz = 0, Tx = 0, Ty = 0, Tz = 0;
  double Px = 0, Py = 0, Pz = 0, Qx = 0, Qy = 0, Qz = 0;
  const int n = v.n;
  const double gir2 = v.global_ir2;
  const double *px = v.px, *py = v.py, *pz = v.pz;
  const double cx = f.shift * f.c[0], cy = f.shift * f.c[1], cz = f.shift * f.c[2];
  const double nx = f.n[0], ny = f.n[1], nz = f.n[2];
  const double un = f.un, a1 = f.a1;
#pragma omp simd PSS_ACC_SIMDLEN reduction(+ : Gx, Gy, Gz, Tx, Ty, Tz, Px, Py, Pz, Qx, Qy, Qz)
  for (int k = 0; k < n; ++k) {
    const double dx = px[k] - x, dy = py[k] - y, dz = pz[k] - z;
    double s, ax, ay, az;
    if (Mode == kEllipsoid) {
      const double mx = v.m[0][k] * dx + v.m[1][k] * dy + v.m[2][k] * dz;
      const double my = v.m[3][k] * dx + v.m[4][k] * dy + v.m[5][k] * dz;
      const double mz = v.m[6][k] * dx + v.m[7][k] * dy + v.m[8][k] * dz;
      s = mx * mx + my * my + mz * mz;
      ax = v.m[0][k] * mx + v.m[3][k] * my + v.m[6][k] * mz;
      ay = v.m[1][k] * mx + v.m[4][k] * my + v.m[7][k] * mz;
      az = v.m[2][k] * mx + v.m[5][k] * my + v.m[8][k] * mz;
    } else {
      const double r2 = (Mode == kPerPoint) ? v.ir2[k] : gir2;
      s = (dx * dx + dy * dy + dz * dz) * r2;
      ax = dx * r2, ay = dy * r2, az = dz * r2;
    }
    // grad_x w_i = -(theta'(r)/r) A_i d_i, A_i = M_i^T M_i (I/h^2 for spheres)
    const double g = s < 1.0 ? -K::derivativeOverR(s < 1.0 ? s : 1.0) : 0.0;
    const double gx = g * ax, gy = g * ay, gz = g * az;
    double ux = dx - cx, uy = dy - cy, uz = dz - cz;
    if (Normals) {
      ux = un * v.nx[k] + (1.0 - un) * ux;
      uy = un * v.ny[k] + (1.0 - un) * uy;
      uz = un * v.nz[k] + (1.0 - un) * uz;
    }
    const double dn = dx * nx + dy * ny + dz * nz;
    const double al = a1 + (1.0 - a1) * (ux * nx + uy * ny + uz * nz);
    const double b1 = al * (ux * f.e1[0] + uy * f.e1[1] + uz * f.e1[2]);
    const double b2 = al * (ux * f.e2[0] + uy * f.e2[1] + uz * f.e2[2]);
    Gx += gx, Gy += gy, Gz += gz;
    Tx += gx * dn, Ty += gy * dn, Tz += gz * dn;
    Px += gx * b1, Py += gy * b1, Pz += gz * b1;
    Qx += gx * b2, Qy += gy * b2, Qz += gz * b2;
  }
  out.G[0] = Gx, out.G[1] = Gy, out.G[2] = Gz;
  out.T[0] = Tx, out.T[1] = Ty, out.T[2] = Tz;
  out.P1[0] = Px, out.P1[1] = Py, out.P1[2] = Pz;
  out.P2[0] = Qx, out.P2[1] = Qy, out.P2[2] = Qz;
}

// Bias pass (math.md 2b): the moments of the local height and slope fits in the value pass's
// frame. Run once per corrected result, not per iteration, so plain loops suffice.
template <typename K, int Mode, bool Normals>
void accumulateQuadric(const NeighborView& v, double x, double y, double z, const QuadricFrame& f,
                       QuadricSums& out) {
  QuadricSums q;
  const double ox = x + f.c[0], oy = y + f.c[1], oz = z + f.c[2];
  for (int k = 0; k < v.n; ++k) {
    const double dx = v.px[k] - x, dy = v.py[k] - y, dz = v.pz[k] - z;
    double s;
    if (Mode == kEllipsoid) {
      const double mx = v.m[0][k] * dx + v.m[1][k] * dy + v.m[2][k] * dz;
      const double my = v.m[3][k] * dx + v.m[4][k] * dy + v.m[5][k] * dz;
      const double mz = v.m[6][k] * dx + v.m[7][k] * dy + v.m[8][k] * dz;
      s = mx * mx + my * my + mz * mz;
    } else {
      s = (dx * dx + dy * dy + dz * dz) * ((Mode == kPerPoint) ? v.ir2[k] : v.global_ir2);
    }
    if (!(s < 1.0)) continue;
    const double w = K::value(s);
    const double ex = v.px[k] - ox, ey = v.py[k] - oy, ez = v.pz[k] - oz;
    const double u1 = ex * f.e1[0] + ey * f.e1[1] + ez * f.e1[2];
    const double u2 = ex * f.e2[0] + ey * f.e2[1] + ez * f.e2[2];
    const double h = ex * f.n[0] + ey * f.n[1] + ez * f.n[2];
    const double a2[3] = {u1 * u1, u1 * u2, u2 * u2};
    q.W += w;
    q.U[0] += w * u1, q.U[1] += w * u2;
    q.U[2] += w * a2[0], q.U[3] += w * a2[1], q.U[4] += w * a2[2];
    q.U[5] += w * a2[0] * u1, q.U[6] += w * a2[0] * u2, q.U[7] += w * a2[2] * u1, q.U[8] += w * a2[2] * u2;
    q.U[9] += w * a2[0] * a2[0], q.U[10] += w * a2[0] * a2[1], q.U[11] += w * a2[0] * a2[2];
    q.U[12] += w * a2[1] * a2[2], q.U[13] += w * a2[2] * a2[2];
    q.Z[0] += w * h, q.Z[1] += w * h * u1, q.Z[2] += w * h * u2;
    q.Z[3] += w * h * a2[0], q.Z[4] += w * h * a2[1], q.Z[5] += w * h * a2[2];
    if (Normals) {
      double mn = v.nx[k] * f.n[0] + v.ny[k] * f.n[1] + v.nz[k] * f.n[2];
      const double sg = mn < 0.0 ? -1.0 : 1.0;
      mn *= sg;
      if (!(mn > 0.34)) continue;  // slope above ~2.8: outside the height field
      const double g1 = -sg * (v.nx[k] * f.e1[0] + v.ny[k] * f.e1[1] + v.nz[k] * f.e1[2]) / mn;
      const double g2 = -sg * (v.nx[k] * f.e2[0] + v.ny[k] * f.e2[1] + v.nz[k] * f.e2[2]) / mn;
      q.NW[0] += w, q.NW[1] += w * u1, q.NW[2] += w * u2;
      q.NW[3] += w * a2[0], q.NW[4] += w * a2[1], q.NW[5] += w * a2[2];
      q.NG[0] += w * g1, q.NG[1] += w * g2, q.NG[2] += w * g1 * u1, q.NG[3] += w * g1 * u2;
      q.NG[4] += w * g2 * u1, q.NG[5] += w * g2 * u2;
    }
  }
  out = q;
}

template <typename K>
Accumulators pick(int mode, bool normals) {
  Accumulators a;
#define PSS_PICK(M)                                                                          \
  if (mode == M) {                                                                           \
    a.value = normals ? &accumulateValue<K, M, true> : &accumulateValue<K, M, false>;         \
    a.gradient = normals ? &accumulateGradient<K, M, true> : &accumulateGradient<K, M, false>; \
    a.quadric = normals ? &accumulateQuadric<K, M, true> : &accumulateQuadric<K, M, false>;     \
  }
  PSS_PICK(kGlobal)
  PSS_PICK(kPerPoint)
  PSS_PICK(kEllipsoid)
#undef PSS_PICK
  return a;
}

inline Accumulators pickKernel(int kernel, int mode, bool normals) {
  switch (kernel) {
    case kWendland: return pick<WendlandKernel>(mode, normals);
    case kGaussian: return pick<GaussianKernel>(mode, normals);
    default: return pick<Poly4Kernel>(mode, normals);
  }
}

}  // namespace PSS_ACC_NS
}  // namespace detail
}  // namespace pss
