// PointSetSurface::Neighborhood: the candidates of one point gathered into contiguous arrays,
// from the surface's public sample view and support index.
#include "pss/surface/point_set_surface.h"

namespace pss {

void PointSetSurface::Neighborhood::ensure(std::size_t k, bool normals, SupportMode mode) {
  if (dx_.size() < k) {
    dx_.resize(k), dy_.resize(k), dz_.resize(k);
    rad_.resize(k);
  }
  if (normals && nx_.size() < k) nx_.resize(k), ny_.resize(k), nz_.resize(k);
  if (mode == SupportMode::PerPoint && ir2_.size() < k) ir2_.resize(k), ir_.resize(k);
  if (mode == SupportMode::Ellipsoid && m_[0].size() < k)
    for (auto& v : m_) v.resize(k);
}

void PointSetSurface::Neighborhood::gather(const PointSetSurface& surface, const Eigen::Vector3d& c) {
  const SampleArrays s = surface.samples();
  const bool has_normals = s.hasNormals();
  const SupportMode mode = s.mode;
  center_ = c;
  serial_ = surface.instanceId();
  normals_ = has_normals;
  mode_ = mode;
  int k = 0;
  const double margin = surface.neighborhoodMargin();
  surface.index().forEachRange(c, [&](std::uint32_t first, std::uint32_t last) {
    ensure(static_cast<std::size_t>(k) + (last - first) + 1, has_normals, mode);
    // Branch-free filter: every candidate is written at slot k, and k advances only when it
    // passes, so the unpredictable accept/reject costs no mispredictions.
    for (std::uint32_t i = first; i < last; ++i) {
      const double dx = s.px[i] - c.x(), dy = s.py[i] - c.y(), dz = s.pz[i] - c.z();
      bool pass;
      if (mode == SupportMode::Ellipsoid) {
        const double* mi = &s.inverse_transform[9 * i];
        const double a = mi[0] * dx + mi[1] * dy + mi[2] * dz;
        const double b = mi[3] * dx + mi[4] * dy + mi[5] * dz;
        const double e = mi[6] * dx + mi[7] * dy + mi[8] * dz;
        const double lim = 1.0 + margin * s.inverse_transform_norm[i];
        pass = a * a + b * b + e * e < lim * lim;
        for (int j = 0; j < 9; ++j) m_[j][k] = mi[j];
      } else {
        const double lim = s.radius[i] + margin;
        pass = dx * dx + dy * dy + dz * dz < lim * lim;
        if (mode == SupportMode::PerPoint) {
          ir2_[k] = s.inv_radius2[i];
          ir_[k] = s.inv_radius[i];
        }
      }
      dx_[k] = s.px[i];
      dy_[k] = s.py[i];
      dz_[k] = s.pz[i];
      rad_[k] = s.radius[i];
      if (has_normals) {
        nx_[k] = s.nx[i];
        ny_[k] = s.ny[i];
        nz_[k] = s.nz[i];
      }
      k += pass ? 1 : 0;
    }
  });
  n_ = k;
}

}  // namespace pss
