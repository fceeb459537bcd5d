#include "pss/surface/bounding_volume_hierarchy.h"

#include <pss/common/exceptions.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace pss {
namespace {

float down(double v) {
  const float f = static_cast<float>(v);
  return static_cast<double>(f) <= v ? f : std::nextafter(f, -std::numeric_limits<float>::infinity());
}

float up(double v) {
  const float f = static_cast<float>(v);
  return static_cast<double>(f) >= v ? f : std::nextafter(f, std::numeric_limits<float>::infinity());
}

}  // namespace

void BoundingVolumeHierarchy::build(const std::vector<Eigen::Vector3d>& lo, const std::vector<Eigen::Vector3d>& hi,
                                    int leaf_size) {
  const std::size_t n = lo.size();
  if (n == 0 || hi.size() != n)
    throw InvalidInputError("BoundingVolumeHierarchy::build: need one upper corner per lower corner and at least one box");
  if (n > std::numeric_limits<std::uint32_t>::max() / 2)
    throw InvalidInputError("BoundingVolumeHierarchy::build: too many boxes (" + std::to_string(n) + ")");
  if (leaf_size < 1)
    throw InvalidInputError("BoundingVolumeHierarchy::build: leaf_size = " + std::to_string(leaf_size) +
                            " must be at least 1");
  Eigen::Vector3d all_lo = lo[0], all_hi = hi[0];
  for (std::size_t i = 0; i < n; ++i) {
    if (!lo[i].allFinite() || !hi[i].allFinite() || !(lo[i].array() <= hi[i].array()).all())
      throw InvalidInputError("BoundingVolumeHierarchy::build: box " + std::to_string(i) + " is empty or not finite");
    all_lo = all_lo.cwiseMin(lo[i]);
    all_hi = all_hi.cwiseMax(hi[i]);
  }
  // Float rays carry a relative error of ~1e-7 of their coordinates; a pad of 1e-5 of the
  // scene keeps the float slab test conservative for origins up to ~100 scene sizes away.
  const double pad = 1e-5 * std::max((all_hi - all_lo).norm(), 1e-30);

  std::vector<Eigen::Vector3d> centre(n);
  for (std::size_t i = 0; i < n; ++i) centre[i] = 0.5 * (lo[i] + hi[i]);
  order_.resize(n);
  for (std::size_t i = 0; i < n; ++i) order_[i] = static_cast<std::uint32_t>(i);
  nodes_.clear();
  nodes_.reserve(2 * (n / static_cast<std::size_t>(leaf_size) + 1));

  // Depth-first layout: a node's left subtree follows it, then its right subtree. Recursion
  // depth is the tree depth, at most log2(n) + 1 for median splits.
  auto recurse = [&](auto&& self, std::uint32_t first, std::uint32_t last) -> std::uint32_t {
    const std::uint32_t index = static_cast<std::uint32_t>(nodes_.size());
    nodes_.push_back(Node());
    Eigen::Vector3d blo = lo[order_[first]], bhi = hi[order_[first]];
    Eigen::Vector3d clo = centre[order_[first]], chi = clo;
    for (std::uint32_t k = first; k < last; ++k) {
      const std::uint32_t i = order_[k];
      blo = blo.cwiseMin(lo[i]);
      bhi = bhi.cwiseMax(hi[i]);
      clo = clo.cwiseMin(centre[i]);
      chi = chi.cwiseMax(centre[i]);
    }
    for (int a = 0; a < 3; ++a) {
      nodes_[index].lo[a] = down(blo(a) - pad);
      nodes_[index].hi[a] = up(bhi(a) + pad);
    }
    const std::uint32_t count = last - first;
    if (count <= static_cast<std::uint32_t>(leaf_size)) {
      nodes_[index].first = first;
      nodes_[index].count = count;
      return index;
    }
    int axis = 0;
    (chi - clo).maxCoeff(&axis);
    const std::uint32_t mid = first + count / 2;
    // Ties broken by index: the split, and with it the tree, is a function of the input alone.
    std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + last,
                     [&](std::uint32_t a, std::uint32_t b) {
                       const double ca = centre[a](axis), cb = centre[b](axis);
                       return ca < cb || (ca == cb && a < b);
                     });
    self(self, first, mid);
    const std::uint32_t right = self(self, mid, last);
    nodes_[index].first = right;
    nodes_[index].count = 0;
    return index;
  };
  recurse(recurse, 0, static_cast<std::uint32_t>(n));
}

}  // namespace pss
