#pragma once
/** \file morton.h
 *  \brief Morton (Z-order) keys of grid cells: a spatially coherent processing order for
 *  per-point loops (neighbouring queries then share cache lines and tree nodes). */
#include <Eigen/Core>

#include <algorithm>
#include <cstdint>

namespace pss {

/** \brief The low 21 bits of v, with two zero bits after each (one axis of a Morton key). */
inline std::uint64_t spreadBits21(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

/** \brief Inverse of spreadBits21: every third bit of v, from bit 0, packed into 21 bits. */
inline std::uint64_t compactBits21(std::uint64_t v) {
  v &= 0x1249249249249249ULL;
  v = (v ^ (v >> 2)) & 0x10c30c30c30c30c3ULL;
  v = (v ^ (v >> 4)) & 0x100f00f00f00f00fULL;
  v = (v ^ (v >> 8)) & 0x1f0000ff0000ffULL;
  v = (v ^ (v >> 16)) & 0x1f00000000ffffULL;
  v = (v ^ (v >> 32)) & 0x1fffffULL;
  return v;
}

/** \brief Morton key of integer cell coordinates (each taken modulo 2^21). */
inline std::uint64_t mortonEncode(std::uint64_t i, std::uint64_t j, std::uint64_t k) {
  return spreadBits21(i) | spreadBits21(j) << 1 | spreadBits21(k) << 2;
}

/** \brief The cell coordinate along \a axis (0, 1, 2) of a Morton key. */
inline std::uint64_t mortonDecode(std::uint64_t key, int axis) { return compactBits21(key >> axis); }

/** \brief Morton key of the cell of edge \a cell (from corner \a lo) that holds x; cells past
 *  2^21 per axis are clamped. Non-finite x, or a non-positive cell: the largest key. */
inline std::uint64_t mortonKey(const Eigen::Vector3d& x, const Eigen::Vector3d& lo, double cell) {
  if (!x.allFinite() || !(cell > 0)) return ~std::uint64_t(0);
  auto q = [&](double v) { return static_cast<std::uint64_t>(std::min(std::max(v / cell, 0.0), 2097151.0)); };
  const Eigen::Vector3d g = x - lo;
  return mortonEncode(q(g.x()), q(g.y()), q(g.z()));
}

}  // namespace pss
