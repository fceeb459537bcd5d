#pragma once
/** \file bounding_volume_hierarchy.h
 *  \brief Flat bounding-volume hierarchy over axis-aligned boxes, for ray queries
 *  (the hierarchy over the per-sample volumes of math.md section 4, [T10, SMI03]).
 *
 *  Nodes live in one array in depth-first order: an inner node's left child is the next
 *  node, its right child is named by index, so a traversal needs no pointers and only a
 *  small fixed stack. Boxes are stored in float, rounded outwards and padded, so a float
 *  slab test never drops a box the double box would meet. Built by median splits along the
 *  longest axis of the centre bounds: depth <= log2(n) + 1, deterministic. O(n log n). */
#include <Eigen/Core>

#include <cstdint>
#include <utility>
#include <vector>

namespace pss {

class BoundingVolumeHierarchy {
public:
  /** \brief One node, 32 bytes. */
  struct Node {
    float lo[3];          ///< box minimum
    std::uint32_t first;  ///< leaf: first position in order(); inner: index of the right child
    float hi[3];          ///< box maximum
    std::uint32_t count;  ///< leaf: number of primitives; inner: 0
    bool leaf() const { return count != 0; }
  };

  /** \brief Largest stack a traversal needs (the depth bound of median splits on 2^32 items). */
  static constexpr int kMaxDepth = 64;

  BoundingVolumeHierarchy() = default;

  /** \brief Builds the hierarchy over boxes [lo_i, hi_i].
   *  \param[in] lo, hi     box corners (n each), lo <= hi, finite
   *  \param[in] leaf_size  most primitives per leaf, >= 1
   *  \throws InvalidInputError on empty or mismatched input, an invalid box or leaf size */
  void build(const std::vector<Eigen::Vector3d>& lo, const std::vector<Eigen::Vector3d>& hi, int leaf_size = 4);

  const std::vector<Node>& nodes() const { return nodes_; }
  /** \brief order()[k] is the input index of the k-th primitive; leaves refer to positions k. */
  const std::vector<std::uint32_t>& order() const { return order_; }
  bool empty() const { return nodes_.empty(); }
  std::size_t memoryBytes() const { return nodes_.size() * sizeof(Node) + order_.size() * sizeof(std::uint32_t); }

  /** \brief Slab test of a node's box against the ray o + t d, t in [tmin, tmax], with
   *  inv_d = 1 / d (infinities allowed). On a hit, \a t_entry is the entry parameter (>= tmin). */
  static bool intersect(const Node& node, const float o[3], const float inv_d[3], float tmin, float tmax,
                        float& t_entry) {
    float t0 = tmin, t1 = tmax;
    for (int k = 0; k < 3; ++k) {
      float a = (node.lo[k] - o[k]) * inv_d[k];
      float b = (node.hi[k] - o[k]) * inv_d[k];
      if (a > b) std::swap(a, b);
      // NaN (0 * inf: the ray lies in a slab plane) compares false and keeps the bound.
      t0 = a > t0 ? a : t0;
      t1 = b < t1 ? b : t1;
    }
    t_entry = t0;
    return t0 <= t1;
  }

private:
  std::vector<Node> nodes_;
  std::vector<std::uint32_t> order_;
};

}  // namespace pss
