#include "pss/surface/support_index.h"

#include <pss/common/exceptions.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace pss {
namespace {

std::uint64_t mix(std::uint64_t k) {
  k ^= k >> 33;
  k *= 0xff51afd7ed558ccdULL;
  k ^= k >> 33;
  return k;
}

}  // namespace

std::int64_t SupportIndex::cellKey(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d g = (x - origin_) / cell_;
  if (!(g.x() >= 0 && g.y() >= 0 && g.z() >= 0)) return -1;  // also rejects NaN
  const std::int64_t ix = static_cast<std::int64_t>(g.x());
  const std::int64_t iy = static_cast<std::int64_t>(g.y());
  const std::int64_t iz = static_cast<std::int64_t>(g.z());
  if (ix >= dims_[0] || iy >= dims_[1] || iz >= dims_[2]) return -1;
  return ix + dims_[0] * (iy + dims_[1] * iz);
}

std::int64_t SupportIndex::slot(std::int64_t key) const {
  std::uint64_t h = mix(static_cast<std::uint64_t>(key)) & mask_;
  while (true) {
    const std::int64_t k = keys_[h];
    if (k == key) return static_cast<std::int64_t>(h);
    if (k < 0) return -1;
    h = (h + 1) & mask_;
  }
}

SupportIndex::Span SupportIndex::candidates(const Eigen::Vector3d& x) const {
  Span s;
  if (keys_.empty()) return s;
  const std::int64_t key = cellKey(x);
  if (key < 0) return s;
  const std::int64_t sl = slot(key);
  if (sl < 0) return s;
  const std::uint32_t c = values_[sl];
  s.first = entries_.data() + offsets_[c];
  s.last = entries_.data() + offsets_[c + 1];
  return s;
}

void SupportIndex::build(const std::vector<Eigen::Vector3d>& centers,
                         const std::vector<Eigen::Vector3d>& half_extents, double cell_size,
                         double max_registrations_per_sample) {
  const std::size_t n = centers.size();
  if (n == 0 || half_extents.size() != n)
    throw InvalidInputError("SupportIndex::build: need one half-extent per centre and at least one centre");
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
  Eigen::Vector3d hi = -lo;
  std::vector<double> ext(n);
  for (std::size_t i = 0; i < n; ++i) {
    lo = lo.cwiseMin(centers[i] - half_extents[i]);
    hi = hi.cwiseMax(centers[i] + half_extents[i]);
    ext[i] = half_extents[i].maxCoeff();
  }
  if (!(cell_size > 0)) {
    std::vector<double> tmp(ext);
    std::nth_element(tmp.begin(), tmp.begin() + n / 2, tmp.end());
    cell_size = tmp[n / 2];
  }
  if (!(cell_size > 0) || !std::isfinite(cell_size))
    throw InvalidInputError("SupportIndex::build: supports must have a positive finite size");

  // Grow the cell until the registrations fit the budget (and the key fits 63 bits).
  std::vector<std::int64_t> count_cells(n);
  while (true) {
    const Eigen::Vector3d span = (hi - lo) / cell_size;
    bool fits = span.maxCoeff() < 2.0e6;
    double total = 0;
    if (fits) {
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d a = ((centers[i] - half_extents[i] - lo) / cell_size).array().floor();
        const Eigen::Vector3d b = ((centers[i] + half_extents[i] - lo) / cell_size).array().floor();
        const Eigen::Vector3d c = b - a + Eigen::Vector3d::Ones();
        total += c.prod();
      }
      fits = total <= max_registrations_per_sample * static_cast<double>(n) && total < 2.0e9;
    }
    if (fits) break;
    cell_size *= 1.5;
  }
  cell_ = cell_size;
  origin_ = lo;
  for (int k = 0; k < 3; ++k) dims_[k] = static_cast<std::int64_t>(std::floor((hi(k) - lo(k)) / cell_)) + 1;

  // (cell key, sample) pairs, sorted by key then sample: deterministic CSR lists.
  std::vector<std::pair<std::int64_t, std::int32_t>> regs;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d a = ((centers[i] - half_extents[i] - lo) / cell_).array().floor();
    const Eigen::Vector3d b = ((centers[i] + half_extents[i] - lo) / cell_).array().floor();
    const std::int64_t x0 = std::max<std::int64_t>(0, static_cast<std::int64_t>(a.x()));
    const std::int64_t y0 = std::max<std::int64_t>(0, static_cast<std::int64_t>(a.y()));
    const std::int64_t z0 = std::max<std::int64_t>(0, static_cast<std::int64_t>(a.z()));
    const std::int64_t x1 = std::min<std::int64_t>(dims_[0] - 1, static_cast<std::int64_t>(b.x()));
    const std::int64_t y1 = std::min<std::int64_t>(dims_[1] - 1, static_cast<std::int64_t>(b.y()));
    const std::int64_t z1 = std::min<std::int64_t>(dims_[2] - 1, static_cast<std::int64_t>(b.z()));
    for (std::int64_t z = z0; z <= z1; ++z)
      for (std::int64_t y = y0; y <= y1; ++y)
        for (std::int64_t x = x0; x <= x1; ++x)
          regs.emplace_back(x + dims_[0] * (y + dims_[1] * z), static_cast<std::int32_t>(i));
  }
  std::sort(regs.begin(), regs.end());

  entries_.resize(regs.size());
  offsets_.clear();
  std::vector<std::int64_t> cell_keys;
  for (std::size_t r = 0; r < regs.size(); ++r) {
    if (r == 0 || regs[r].first != regs[r - 1].first) {
      offsets_.push_back(static_cast<std::uint32_t>(r));
      cell_keys.push_back(regs[r].first);
    }
    entries_[r] = regs[r].second;
  }
  offsets_.push_back(static_cast<std::uint32_t>(regs.size()));

  std::uint64_t cap = 16;
  while (cap < 2 * cell_keys.size()) cap <<= 1;
  mask_ = cap - 1;
  keys_.assign(cap, -1);
  values_.assign(cap, 0);
  for (std::size_t c = 0; c < cell_keys.size(); ++c) {
    std::uint64_t h = mix(static_cast<std::uint64_t>(cell_keys[c])) & mask_;
    while (keys_[h] >= 0) h = (h + 1) & mask_;
    keys_[h] = cell_keys[c];
    values_[h] = static_cast<std::uint32_t>(c);
  }
}

std::size_t SupportIndex::memoryBytes() const {
  return keys_.size() * sizeof(std::int64_t) + values_.size() * sizeof(std::uint32_t) +
         offsets_.size() * sizeof(std::uint32_t) + entries_.size() * sizeof(std::int32_t);
}

}  // namespace pss
