// RayIntersection, stage 2: the occupancy grid (cells flagged where a volume may overlap
// them, with a surface plane per cell for the start estimate).
#include <pss/common/detail/util.h>
#include "pss/surface/ray_intersection.h"

#include "ray_workspace.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

namespace pss {

void RayIntersection::buildGrid(const std::vector<Eigen::Vector3d>& lo, const std::vector<Eigen::Vector3d>& hi) {
  const PointSetSurface& s = *surface_;
  const PointSetSurface::SampleArrays sa = s.samples();
  const std::size_t n = sa.size;
  Eigen::Vector3d blo = lo[0], bhi = hi[0];
  for (std::size_t i = 0; i < n; ++i) blo = blo.cwiseMin(lo[i]), bhi = bhi.cwiseMax(hi[i]);
  // A pad far above rounding and far below any cell: flags stay conservative.
  const double pad = 1e-9 * std::max((bhi - blo).norm(), 1e-300);
  blo.array() -= pad;
  bhi.array() += pad;
  const Eigen::Vector3d ext = bhi - blo;
  double cell = options_.grid_cell * s.typicalRadius();
  auto count = [&](double c) {
    double total = 1.0;
    for (int k = 0; k < 3; ++k) total *= std::floor(ext(k) / c) + 1.0;
    return total;
  };
  while (count(cell) > double(1 << 25)) cell *= 1.25;
  grid_cell_ = cell;
  grid_origin_ = blo;
  for (int k = 0; k < 3; ++k) grid_dims_[k] = static_cast<std::int64_t>(std::floor(ext(k) / cell)) + 1;
  const std::int64_t nx = grid_dims_[0], ny = grid_dims_[1];
  grid_.assign(static_cast<std::size_t>(nx * ny * grid_dims_[2]), 0u);
  // Cells flagged by a support larger than the typical (median) one lie in a sparse region.
  grid_sparse_.assign(grid_.size(), 0);
  const double sparse_radius = 1.1 * s.typicalRadius();
  auto cellOf = [&](double v, int k) {
    const double g = std::floor((v - grid_origin_(k)) / cell);
    return std::min(std::max(static_cast<std::int64_t>(g), std::int64_t(0)), grid_dims_[k] - 1);
  };
  // Flags: the cells of a volume's box that also meet its ball (radius r holds every support)
  // and, with slabs, its slab. Each test is conservative, so every point of a volume lies in
  // a flagged cell.
  const double half = 0.5 * cell;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p(sa.px[i], sa.py[i], sa.pz[i]);
    const double r = sa.radius[i] + pad;
    std::int64_t a[3], b[3];
    for (int k = 0; k < 3; ++k) a[k] = cellOf(lo[i](k) - pad, k), b[k] = cellOf(hi[i](k) + pad, k);
    for (std::int64_t z = a[2]; z <= b[2]; ++z)
      for (std::int64_t y = a[1]; y <= b[1]; ++y)
        for (std::int64_t x = a[0]; x <= b[0]; ++x) {
          const Eigen::Vector3d cl = grid_origin_ + cell * Eigen::Vector3d(double(x), double(y), double(z));
          double d2 = 0.0;
          for (int k = 0; k < 3; ++k) {
            const double g = std::max(std::max(cl(k) - p(k), p(k) - (cl(k) + cell)), 0.0);
            d2 += g * g;
          }
          if (d2 > r * r) continue;
          if (slabs_) {
            const Eigen::Vector3d nn(sa.nx[i], sa.ny[i], sa.nz[i]);
            const Eigen::Vector3d cc = cl + Eigen::Vector3d::Constant(half);
            if (std::abs(nn.dot(cc - p)) > tau_[i] + half * nn.cwiseAbs().sum() + pad) continue;
          }
          std::uint32_t& v = grid_[static_cast<std::size_t>((z * ny + y) * nx + x)];
          if (v == 0) v = 1;
          if (sa.radius[i] > sparse_radius) grid_sparse_[static_cast<std::size_t>((z * ny + y) * nx + x)] = 1;
        }
  }
  // Surface planes: in every cell that holds sample centres, (c(x), n(x)) at their centroid.
  std::vector<Eigen::Vector3d> sum;
  std::vector<int> members;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p(sa.px[i], sa.py[i], sa.pz[i]);
    std::uint32_t& v = grid_[static_cast<std::size_t>((cellOf(p.z(), 2) * ny + cellOf(p.y(), 1)) * nx + cellOf(p.x(), 0))];
    if (v < 2) {
      v = 2 + static_cast<std::uint32_t>(sum.size());
      sum.push_back(Eigen::Vector3d::Zero());
      members.push_back(0);
    }
    sum[v - 2] += p;
    ++members[v - 2];
  }
  // Where the samples are sparse compared with the cells (supports much larger than the
  // typical one), a run of flagged cells can pass no cell that holds samples and would get no
  // start estimate. Flagged cells without a sample-holding cell in their 3 x 3 x 3 block get a
  // plane of their own, evaluated at the cell centre (on dense samplings there are none).
  const std::size_t sample_planes = sum.size();
  grid_sample_planes_ = sample_planes;
  std::vector<Eigen::Vector3d> at(sum.size());
  for (std::size_t k = 0; k < sum.size(); ++k) at[k] = sum[k] / double(members[k]);
  const std::int64_t nz = grid_dims_[2];
  for (std::int64_t z = 0; z < nz; ++z)
    for (std::int64_t y = 0; y < ny; ++y)
      for (std::int64_t x = 0; x < nx; ++x) {
        std::uint32_t& v = grid_[static_cast<std::size_t>((z * ny + y) * nx + x)];
        if (v != 1) continue;
        bool near = false;
        for (std::int64_t dz = -1; dz <= 1 && !near; ++dz)
          for (std::int64_t dy = -1; dy <= 1 && !near; ++dy)
            for (std::int64_t dx = -1; dx <= 1 && !near; ++dx) {
              const std::int64_t xx = x + dx, yy = y + dy, zz = z + dz;
              if (xx < 0 || yy < 0 || zz < 0 || xx >= nx || yy >= ny || zz >= nz) continue;
              const std::uint32_t w = grid_[static_cast<std::size_t>((zz * ny + yy) * nx + xx)];
              near = w >= 2 && w - 2 < sample_planes;
            }
        if (near) continue;
        v = 2 + static_cast<std::uint32_t>(at.size());
        at.push_back(grid_origin_ + cell * Eigen::Vector3d(double(x) + 0.5, double(y) + 0.5, double(z) + 0.5));
      }
  grid_plane_.assign(7 * at.size(), 0.0);
  const int threads = detail::threadCount(options_.threads);
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
  for (std::int64_t k = 0; k < static_cast<std::int64_t>(at.size()); ++k) {
    // A fresh neighbourhood per cell: the planes do not depend on the thread count.
    PointSetSurface::Neighborhood& nb = detail::rayWorkspace().neighborhood;
    nb.clear();
    const SurfaceEvaluation e = s.evaluateLocal(at[k], false, nb);
    if (!e.defined()) continue;  // zero normal: the cell gives no estimate
    for (int j = 0; j < 3; ++j) grid_plane_[7 * k + j] = e.centroid(j), grid_plane_[7 * k + 3 + j] = e.normal(j);
    grid_plane_[7 * k + 6] = e.scale;  // the local support radius: sparse regions have larger planes
  }
}

}  // namespace pss
