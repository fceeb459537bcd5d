#include <pss/common/detail/util.h>
#include "pss/surface/support_index.h"

#include <pss/common/exceptions.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <parallel/algorithm>

#include <omp.h>

namespace pss {
namespace {

std::uint64_t mix(std::uint64_t k) {
  k ^= k >> 33;
  k *= 0xff51afd7ed558ccdULL;
  k ^= k >> 33;
  return k;
}

}  // namespace

void SupportIndex::Level::rowRange(std::int64_t x0, std::int64_t x1, std::int64_t y, std::int64_t z,
                                   std::uint32_t& a, std::uint32_t& b) const {
  if (dense) {
    const std::int64_t row = dims[0] * (y + dims[1] * z);
    a = offsets[row + x0];
    b = offsets[row + x1 + 1];
    return;
  }
  a = b = 0;
  const std::int64_t key = y + dims[1] * z;
  std::uint64_t h = mix(static_cast<std::uint64_t>(key)) & mask;
  while (keys[h] != key) {
    if (keys[h] < 0) return;
    h = (h + 1) & mask;
  }
  const std::uint32_t r = slots[h];
  const auto first = cell_x.begin() + row_start[r], last = cell_x.begin() + row_start[r + 1];
  const auto lo = std::lower_bound(first, last, static_cast<std::int32_t>(x0));
  const auto hi = std::upper_bound(lo, last, static_cast<std::int32_t>(x1));
  if (lo == hi) return;
  a = offsets[static_cast<std::size_t>(lo - cell_x.begin())];
  b = offsets[static_cast<std::size_t>(hi - cell_x.begin())];
}

void SupportIndex::build(const std::vector<Eigen::Vector3d>& centers,
                         const std::vector<Eigen::Vector3d>& half_extents, int threads, const Frame* frame) {
  threads = detail::threadCount(threads);
  const std::size_t n = centers.size();
  if (n == 0 || half_extents.size() != n)
    throw InvalidInputError("SupportIndex::build: need one half-extent per centre and at least one centre");
  if (n > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw InvalidInputError("SupportIndex::build: too many samples");
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
  Eigen::Vector3d hi = -lo;
  std::vector<double> ext(n);
  double emin = std::numeric_limits<double>::max(), emax = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double e = half_extents[i].maxCoeff();
    if (!(half_extents[i].minCoeff() > 0.0) || !std::isfinite(e) || !centers[i].allFinite())
      throw InvalidInputError("SupportIndex::build: support " + std::to_string(i) +
                              " has a non-positive or non-finite extent or centre");
    ext[i] = e;
    emin = std::min(emin, e);
    emax = std::max(emax, e);
    lo = lo.cwiseMin(centers[i]);
    hi = hi.cwiseMax(centers[i]);
  }
  if (frame) {
    if (!((lo.array() >= frame->lo.array()).all() && (hi.array() <= frame->hi.array()).all() &&
          emin >= frame->min_extent && emax <= frame->max_extent && frame->min_extent > 0.0))
      throw InvalidInputError("SupportIndex::build: a centre or extent lies outside the given frame");
    lo = frame->lo;
    hi = frame->hi;
    emin = frame->min_extent;
    emax = frame->max_extent;
  }
  origin_ = lo;
  // Finest cell: the smallest support, but never so fine that the grid would exceed 2^18
  // cells per axis (a cell key then fits 57 bits, with the level above it).
  double c0 = std::max(emin / kReach, (hi - lo).maxCoeff() / double(1 << 18));
  int nlevels = 1;
  while (kReach * c0 * std::ldexp(1.0, nlevels - 1) < emax) ++nlevels;

  // Level and cell key of every sample; stored order = (level, key, input index).
  std::vector<int> level(n);
  std::vector<std::int64_t> key(n);
  std::vector<Level> levels(nlevels);
  for (int l = 0; l < nlevels; ++l) {
    Level& L = levels[l];
    L.cell = c0 * std::ldexp(1.0, l);
    for (int k = 0; k < 3; ++k) L.dims[k] = static_cast<std::int64_t>(std::floor((hi(k) - lo(k)) / L.cell)) + 1;
  }
#pragma omp parallel for schedule(static) num_threads(threads)
  for (std::int64_t i = 0; i < static_cast<std::int64_t>(n); ++i) {
    int l = 0;
    while (kReach * levels[l].cell < ext[i] && l + 1 < nlevels) ++l;
    level[i] = l;
    const Level& L = levels[l];
    const Eigen::Vector3d g = (centers[i] - lo) / L.cell;
    std::int64_t c[3];
    for (int k = 0; k < 3; ++k)
      c[k] = std::min<std::int64_t>(L.dims[k] - 1, std::max<std::int64_t>(0, static_cast<std::int64_t>(std::floor(g(k)))));
    key[i] = c[0] + L.dims[0] * (c[1] + L.dims[1] * c[2]);
  }
  // One sort of packed (level, cell key, index) words; the keys are unique, so the order
  // does not depend on the algorithm (GCC's parallel sort over the OpenMP threads).
  std::vector<std::pair<std::uint64_t, std::int32_t>> packed(n);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (std::int64_t i = 0; i < static_cast<std::int64_t>(n); ++i)
    packed[i] = {(static_cast<std::uint64_t>(level[i]) << 57) | static_cast<std::uint64_t>(key[i]),
                 static_cast<std::int32_t>(i)};
  if (threads > 1)
    __gnu_parallel::sort(packed.begin(), packed.end(), __gnu_parallel::default_parallel_tag(threads));
  else
    std::sort(packed.begin(), packed.end());
  order_.resize(n);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (std::int64_t k = 0; k < static_cast<std::int64_t>(n); ++k) order_[k] = packed[k].second;
  levels_.clear();
  std::size_t pos = 0;
  for (int l = 0; l < nlevels; ++l) {
    Level& L = levels[l];
    const std::size_t first = pos;
    while (pos < n && level[order_[pos]] == l) ++pos;
    if (pos == first) continue;  // empty level: not visited by queries
    L.first = static_cast<std::uint32_t>(first);
    L.last = static_cast<std::uint32_t>(pos);
    const std::int64_t cells = L.dims[0] * L.dims[1] * L.dims[2];
    const std::size_t count = pos - first;
    L.dense = cells <= std::max<std::int64_t>(std::int64_t(1) << 20, 4 * static_cast<std::int64_t>(count));
    if (L.dense) {
      L.offsets.assign(static_cast<std::size_t>(cells) + 1, 0);
      for (std::size_t k = first; k < pos; ++k) ++L.offsets[key[order_[k]] + 1];
      L.offsets[0] = static_cast<std::uint32_t>(first);
      for (std::int64_t c = 0; c < cells; ++c) L.offsets[c + 1] += L.offsets[c];
    } else {
      // Occupied cells in key order (x fastest): each row's cells are consecutive.
      L.offsets.clear();
      L.cell_x.clear();
      L.row_start.clear();
      std::vector<std::int64_t> rows;
      std::int64_t last_key = -1;
      for (std::size_t k = first; k < pos; ++k) {
        const std::int64_t kk = key[order_[k]];
        if (kk == last_key) continue;
        last_key = kk;
        const std::int64_t row = kk / L.dims[0];
        if (rows.empty() || rows.back() != row) {
          rows.push_back(row);
          L.row_start.push_back(static_cast<std::uint32_t>(L.cell_x.size()));
        }
        L.cell_x.push_back(static_cast<std::int32_t>(kk - row * L.dims[0]));
        L.offsets.push_back(static_cast<std::uint32_t>(k));
      }
      L.offsets.push_back(static_cast<std::uint32_t>(pos));
      L.row_start.push_back(static_cast<std::uint32_t>(L.cell_x.size()));
      std::uint64_t cap = 16;
      while (cap < 2 * rows.size()) cap <<= 1;
      L.mask = cap - 1;
      L.keys.assign(cap, -1);
      L.slots.assign(cap, 0);
      for (std::size_t r = 0; r < rows.size(); ++r) {
        std::uint64_t h = mix(static_cast<std::uint64_t>(rows[r])) & L.mask;
        while (L.keys[h] >= 0) h = (h + 1) & L.mask;
        L.keys[h] = rows[r];
        L.slots[h] = static_cast<std::uint32_t>(r);
      }
    }
    levels_.push_back(std::move(L));
  }
}

std::vector<std::int32_t> SupportIndex::candidates(const Eigen::Vector3d& x) const {
  std::vector<std::int32_t> out;
  forEachRange(x, [&](std::uint32_t a, std::uint32_t b) {
    for (std::uint32_t k = a; k < b; ++k) out.push_back(order_[k]);
  });
  std::sort(out.begin(), out.end());
  return out;
}

std::size_t SupportIndex::memoryBytes() const {
  std::size_t bytes = order_.size() * sizeof(std::int32_t);
  for (const Level& L : levels_)
    bytes += L.offsets.size() * sizeof(std::uint32_t) + L.keys.size() * sizeof(std::int64_t) +
             L.slots.size() * sizeof(std::uint32_t) + L.cell_x.size() * sizeof(std::int32_t) +
             L.row_start.size() * sizeof(std::uint32_t);
  return bytes;
}

}  // namespace pss
