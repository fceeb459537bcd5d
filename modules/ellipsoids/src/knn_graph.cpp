// k-nearest-neighbour graph over a nanoflann k-d tree (header-only, libnanoflann-dev).
#include "pss/common/exceptions.h"
#include "pss/ellipsoids/covariance_ellipsoid.h"

#include <nanoflann.hpp>

#include <omp.h>

#include <string>

namespace pss {
namespace {

struct PositionsAdaptor {
  const std::vector<Eigen::Vector3d>& pts;
  std::size_t kdtree_get_point_count() const { return pts.size(); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const { return pts[i](static_cast<Eigen::Index>(d)); }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PositionsAdaptor>,
                                                 PositionsAdaptor, 3, unsigned>;

}  // namespace

std::vector<std::vector<int>> kNearestNeighborGraph(const std::vector<Eigen::Vector3d>& positions, int k, int threads) {
  const int n = static_cast<int>(positions.size());
  if (k < 1 || k >= n)
    throw InvalidInputError("kNearestNeighborGraph: k = " + std::to_string(k) + " must be in [1, " +
                            std::to_string(n - 1) + "] for " + std::to_string(n) + " points");
  PositionsAdaptor adaptor{positions};
  Tree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(12));
  tree.buildIndex();
  std::vector<std::vector<int>> out(n);
#pragma omp parallel num_threads(threads > 0 ? threads : omp_get_max_threads())
  {
    std::vector<unsigned> idx(k + 1);
    std::vector<double> d2(k + 1);
#pragma omp for schedule(dynamic, 1024)
    for (int i = 0; i < n; ++i) {
      const std::size_t found = tree.knnSearch(positions[i].data(), k + 1, idx.data(), d2.data());
      auto& list = out[i];
      list.reserve(k);
      for (std::size_t j = 0; j < found && static_cast<int>(list.size()) < k; ++j)
        if (static_cast<int>(idx[j]) != i) list.push_back(static_cast<int>(idx[j]));
    }
  }
  return out;
}

}  // namespace pss
