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
  if (offsets_.empty()) return s;
  const std::int64_t key = cellKey(x);
  if (key < 0) return s;
  if (dense_) {
    s.first = entries_.data() + offsets_[key];
    s.last = entries_.data() + offsets_[key + 1];
    return s;
  }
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

  // Cell range of every support box.
  struct Range {
    std::int64_t x0, y0, z0, x1, y1, z1;
  };
  std::vector<Range> ranges(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d a = ((centers[i] - half_extents[i] - lo) / cell_).array().floor();
    const Eigen::Vector3d b = ((centers[i] + half_extents[i] - lo) / cell_).array().floor();
    Range& r = ranges[i];
    r.x0 = std::max<std::int64_t>(0, static_cast<std::int64_t>(a.x()));
    r.y0 = std::max<std::int64_t>(0, static_cast<std::int64_t>(a.y()));
    r.z0 = std::max<std::int64_t>(0, static_cast<std::int64_t>(a.z()));
    r.x1 = std::min<std::int64_t>(dims_[0] - 1, static_cast<std::int64_t>(b.x()));
    r.y1 = std::min<std::int64_t>(dims_[1] - 1, static_cast<std::int64_t>(b.y()));
    r.z1 = std::min<std::int64_t>(dims_[2] - 1, static_cast<std::int64_t>(b.z()));
  }
  auto forEachCell = [&](const Range& r, auto&& f) {
    for (std::int64_t z = r.z0; z <= r.z1; ++z)
      for (std::int64_t y = r.y0; y <= r.y1; ++y) {
        const std::int64_t row = dims_[0] * (y + dims_[1] * z);
        for (std::int64_t x = r.x0; x <= r.x1; ++x) f(row + x);
      }
  };

  // Two counting passes (no sort): count per cell, prefix sums, then fill with samples in
  // ascending order, so every cell list is sorted and the build is deterministic.
  const std::int64_t total_cells = dims_[0] * dims_[1] * dims_[2];
  dense_ = total_cells <= std::max<std::int64_t>(std::int64_t(1) << 22, 8 * static_cast<std::int64_t>(n));
  keys_.clear();
  values_.clear();
  std::vector<std::uint32_t> cursor;
  if (dense_) {
    offsets_.assign(static_cast<std::size_t>(total_cells) + 1, 0);
    for (const Range& r : ranges) forEachCell(r, [&](std::int64_t key) { ++offsets_[key + 1]; });
    for (std::int64_t c = 0; c < total_cells; ++c) offsets_[c + 1] += offsets_[c];
    entries_.resize(offsets_.back());
    cursor.assign(offsets_.begin(), offsets_.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      forEachCell(ranges[i], [&](std::int64_t key) { entries_[cursor[key]++] = static_cast<std::int32_t>(i); });
    return;
  }
  // Sparse: open-addressing table from cell key to a dense cell id, grown as cells appear.
  std::uint64_t cap = 1024;
  mask_ = cap - 1;
  keys_.assign(cap, -1);
  values_.assign(cap, 0);
  std::vector<std::uint32_t> counts;
  auto insert = [&](std::int64_t key) -> std::uint32_t {
    std::uint64_t h = mix(static_cast<std::uint64_t>(key)) & mask_;
    while (keys_[h] >= 0) {
      if (keys_[h] == key) return values_[h];
      h = (h + 1) & mask_;
    }
    keys_[h] = key;
    values_[h] = static_cast<std::uint32_t>(counts.size());
    counts.push_back(0);
    if (2 * counts.size() > cap) {  // keep the load below one half
      std::vector<std::int64_t> old_keys;
      std::vector<std::uint32_t> old_values;
      old_keys.swap(keys_);
      old_values.swap(values_);
      cap *= 2;
      mask_ = cap - 1;
      keys_.assign(cap, -1);
      values_.assign(cap, 0);
      for (std::size_t j = 0; j < old_keys.size(); ++j) {
        if (old_keys[j] < 0) continue;
        std::uint64_t g = mix(static_cast<std::uint64_t>(old_keys[j])) & mask_;
        while (keys_[g] >= 0) g = (g + 1) & mask_;
        keys_[g] = old_keys[j];
        values_[g] = old_values[j];
      }
    }
    return static_cast<std::uint32_t>(counts.size() - 1);
  };
  for (const Range& r : ranges) forEachCell(r, [&](std::int64_t key) { ++counts[insert(key)]; });
  offsets_.assign(counts.size() + 1, 0);
  for (std::size_t c = 0; c < counts.size(); ++c) offsets_[c + 1] = offsets_[c] + counts[c];
  entries_.resize(offsets_.back());
  cursor.assign(offsets_.begin(), offsets_.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    forEachCell(ranges[i], [&](std::int64_t key) {
      entries_[cursor[values_[slot(key)]]++] = static_cast<std::int32_t>(i);
    });
}

std::size_t SupportIndex::memoryBytes() const {
  return keys_.size() * sizeof(std::int64_t) + values_.size() * sizeof(std::uint32_t) +
         offsets_.size() * sizeof(std::uint32_t) + entries_.size() * sizeof(std::int32_t);
}

}  // namespace pss
