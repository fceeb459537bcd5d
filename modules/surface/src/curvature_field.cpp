#include "curvature_field.h"

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <limits>
#include <numeric>

namespace pss {
namespace detail {

bool CurvatureField::cellOf(const Eigen::Vector3d& x, std::int64_t c[3]) const {
  for (int d = 0; d < 3; ++d) {
    const double g = std::floor(x(d) / cell_);
    if (!(std::abs(g) < double(kBias - 2))) return false;  // also rejects NaN
    c[d] = static_cast<std::int64_t>(g);
  }
  return true;
}

void CurvatureField::build(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals,
                           const std::vector<double>& mean_curvature, double cell, int threads, int min_estimates) {
  cell_ = cell;
  slot_.clear();
  values_.clear();
  // Bin the usable estimates by cell, in a fixed order (cell key, then input index).
  std::vector<std::pair<std::int64_t, std::uint32_t>> binned;
  binned.reserve(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i) {
    std::int64_t c[3];
    if (!std::isfinite(mean_curvature[i]) || !cellOf(positions[i], c)) continue;
    binned.emplace_back(key(c[0], c[1], c[2]), static_cast<std::uint32_t>(i));
  }
  std::sort(binned.begin(), binned.end());
  std::vector<std::uint32_t> first;  // run start of each occupied cell in `binned`
  std::vector<std::int64_t> cells;
  for (std::size_t r = 0; r < binned.size(); ++r)
    if (r == 0 || binned[r].first != binned[r - 1].first) {
      slot_.emplace(binned[r].first, static_cast<std::uint32_t>(cells.size()));
      cells.push_back(binned[r].first);
      first.push_back(static_cast<std::uint32_t>(r));
    }
  first.push_back(static_cast<std::uint32_t>(binned.size()));
  values_.assign(cells.size(), Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));

#pragma omp parallel num_threads(threads)
  {
    std::vector<double> h;
#pragma omp for schedule(dynamic, 64)
    for (std::int64_t s = 0; s < static_cast<std::int64_t>(cells.size()); ++s) {
      const std::int64_t kk = cells[s];
      const std::int64_t ci = (kk >> 42) - kBias, cj = ((kk >> 21) & ((std::int64_t(1) << 21) - 1)) - kBias,
                         ck = (kk & ((std::int64_t(1) << 21) - 1)) - kBias;
      const Eigen::Vector3d ref = normals[binned[first[s]].second];
      h.clear();
      for (std::int64_t dz = -1; dz <= 1; ++dz)
        for (std::int64_t dy = -1; dy <= 1; ++dy)
          for (std::int64_t dx = -1; dx <= 1; ++dx) {
            const auto it = slot_.find(key(ci + dx, cj + dy, ck + dz));
            if (it == slot_.end()) continue;
            for (std::uint32_t r = first[it->second]; r < first[it->second + 1]; ++r) {
              const std::uint32_t i = binned[r].second;
              h.push_back(normals[i].dot(ref) < 0 ? -mean_curvature[i] : mean_curvature[i]);
            }
          }
      if (static_cast<int>(h.size()) < min_estimates) continue;
      // The median: robust to the heavy tail of estimates from nearly isotropic frames.
      const std::size_t m = h.size() / 2;
      std::nth_element(h.begin(), h.begin() + m, h.end());
      double med = h[m];
      if (h.size() % 2 == 0) med = 0.5 * (med + *std::max_element(h.begin(), h.begin() + m));
      values_[s] = med * ref;
    }
  }
  dense_.clear();
  if (cells.empty()) return;
  std::int64_t lo[3] = {INT64_MAX, INT64_MAX, INT64_MAX}, hi[3] = {INT64_MIN, INT64_MIN, INT64_MIN};
  auto unpack = [](std::int64_t kk, std::int64_t c[3]) {
    c[0] = (kk >> 42) - kBias;
    c[1] = ((kk >> 21) & ((std::int64_t(1) << 21) - 1)) - kBias;
    c[2] = (kk & ((std::int64_t(1) << 21) - 1)) - kBias;
  };
  for (const std::int64_t kk : cells) {
    std::int64_t c[3];
    unpack(kk, c);
    for (int d = 0; d < 3; ++d) lo[d] = std::min(lo[d], c[d]), hi[d] = std::max(hi[d], c[d]);
  }
  std::int64_t total = 1;
  for (int d = 0; d < 3; ++d) {
    lo_[d] = lo[d];
    dims_[d] = hi[d] - lo[d] + 1;
    total *= dims_[d];
  }
  if (total > std::max<std::int64_t>(std::int64_t(1) << 21, 8 * static_cast<std::int64_t>(cells.size()))) return;
  dense_.assign(static_cast<std::size_t>(total), Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  for (std::size_t s = 0; s < cells.size(); ++s) {
    std::int64_t c[3];
    unpack(cells[s], c);
    dense_[static_cast<std::size_t>((c[0] - lo_[0]) + dims_[0] * ((c[1] - lo_[1]) + dims_[1] * (c[2] - lo_[2])))] = values_[s];
  }
}

Eigen::Vector3d CurvatureField::at(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  if (values_.empty()) return nan;
  // Values live at cell centres: interpolate between the eight centres around x.
  const Eigen::Vector3d g = x / cell_ - Eigen::Vector3d::Constant(0.5);
  std::int64_t c[3];
  if (!cellOf(g * cell_, c)) return nan;
  const Eigen::Vector3d f(g.x() - double(c[0]), g.y() - double(c[1]), g.z() - double(c[2]));
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double ws = 0.0;
  for (int corner = 0; corner < 8; ++corner) {
    const int a = corner & 1, b = (corner >> 1) & 1, e = (corner >> 2) & 1;
    const Eigen::Vector3d* vp;
    if (!dense_.empty()) {
      const std::int64_t x = c[0] + a - lo_[0], y = c[1] + b - lo_[1], z = c[2] + e - lo_[2];
      if (x < 0 || y < 0 || z < 0 || x >= dims_[0] || y >= dims_[1] || z >= dims_[2]) continue;
      vp = &dense_[static_cast<std::size_t>(x + dims_[0] * (y + dims_[1] * z))];
    } else {
      const auto it = slot_.find(key(c[0] + a, c[1] + b, c[2] + e));
      if (it == slot_.end()) continue;
      vp = &values_[it->second];
    }
    const Eigen::Vector3d& v = *vp;
    if (!v.allFinite()) continue;
    const double w = (a ? f.x() : 1.0 - f.x()) * (b ? f.y() : 1.0 - f.y()) * (e ? f.z() : 1.0 - f.z());
    sum += w * v;
    ws += w;
  }
  if (!(ws > 1e-6)) return nan;
  return sum / ws;
}

}  // namespace detail
}  // namespace pss
