// The estimation of a whole point set on plain data: graph, estimates in parallel, orientation.
#include <pss/common/detail/util.h>
#include "pss/ellipsoids/covariance_ellipsoid_pipeline.h"

#include "pss/common/exceptions.h"
#include "pss/common/normal_orientation.h"

#include <omp.h>

#include <string>
#include <utility>

namespace pss {

namespace {

void validate(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals, int k,
              const CovarianceEllipsoidOptions& o, const NeighborGraph* knn) {
  const std::string fn = "estimateCovarianceEllipsoids: ";
  const int n = static_cast<int>(positions.size());
  if (n == 0) throw InvalidInputError(fn + "the point set is empty");
  if (k < 3) throw InvalidInputError(fn + "k = " + std::to_string(k) + " must be at least 3");
  if (k >= n)
    throw InvalidInputError(fn + "k = " + std::to_string(k) + " needs more than k points, got " + std::to_string(n));
  for (int i = 0; i < n; ++i)
    if (!positions[i].allFinite())
      throw InvalidInputError(fn + "point " + std::to_string(i) + " has a non-finite coordinate");
  if (!normals.empty() && normals.size() != positions.size())
    throw InvalidInputError(fn + std::to_string(normals.size()) + " normals for " + std::to_string(n) + " points");
  if (knn && knn->size() != positions.size())
    throw InvalidInputError(fn + std::to_string(knn->size()) + " neighbour lists for " + std::to_string(n) + " points");
  if (!(o.scale > 0.0) || !std::isfinite(o.scale))
    throw InvalidInputError(fn + "scale = " + std::to_string(o.scale) + " must be positive");
  if (!(o.min_coverage >= 0.0) || !(o.min_coverage <= 1.0))
    throw InvalidInputError(fn + "min_coverage = " + std::to_string(o.min_coverage) + " must be in [0, 1]");
  if (!(o.normal_axis_ratio >= 0.0) || !(o.sagitta_factor >= 0.0) || !(o.sphere_ratio >= 0.0))
    throw InvalidInputError(fn + "normal_axis_ratio, sagitta_factor and sphere_ratio must be >= 0");
  if (o.sectors < 0 || o.sectors == 1 || o.sectors == 2)
    throw InvalidInputError(fn + "sectors = " + std::to_string(o.sectors) + " must be 0 (off) or at least 3");
  if (o.sectors > 0 && o.sector_count < 1)
    throw InvalidInputError(fn + "sector_count = " + std::to_string(o.sector_count) + " must be at least 1");
}

}  // namespace

namespace detail {

void EstimateVectorSink::put(int i, const EllipsoidEstimate& e) { out[i] = e; }
void EstimateVectorSink::flip(int i) { out[i].ellipsoid.flip(); }

void estimateCovarianceEllipsoids(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals,
                                  int k, const CovarianceEllipsoidOptions& o, const NeighborGraph* knn,
                                  EllipsoidSink& sink, SymmetricNeighborGraph* graph_out) {
  validate(positions, normals, k, o, knn);
  const int n = static_cast<int>(positions.size());
  // Our own graph is built in Morton order: neighbours are then near in memory, so the kNN
  // queries, the symmetrisation, the covariance gathers and the orientation walk stay in cache
  // instead of missing on every edge of a scan stored in acquisition (or random) order. Ties
  // of the kNN are broken by the spatial index instead of the input index; nothing else
  // depends on the order. A caller's graph is used in the caller's order.
  // mo.order: working index -> caller index (empty: identity).
  MortonOrder mo;
  if (!knn)
    mo = mortonOrder(positions);
  else
    mo.sorted.assign(positions.begin(), positions.end());
  const LargeVector<Eigen::Vector3d>& pos = mo.sorted;
  const LargeVector<int>& order = mo.order;
  auto caller = [&](int w) { return order.empty() ? w : order[w]; };

  SymmetricNeighborGraph graph =
      symmetricNeighborGraph(knn ? *knn : kNearestNeighborGraph(mo, k, o.threads), o.symmetrize,
                             /*clean=*/knn == nullptr, o.threads);

  // Estimates straight to the sink; the normals stay here, compactly, for the orientation walk.
  const bool orient_by_reference = !normals.empty();
  const bool propagate = !orient_by_reference && o.orient;
  LargeVector<Eigen::Vector3d> nrm(propagate ? n : 0);
  LargeVector<char> usable(propagate ? n : 0);
#pragma omp parallel num_threads(detail::threadCount(o.threads))
  {
    Eigen::Matrix3Xd buf(3, 64);
#pragma omp for schedule(dynamic, 512)
    for (int w = 0; w < n; ++w) {
      Eigen::Index deg = 0;
      graph.forEach(w, [&](int j) {
        if (deg == buf.cols()) buf.conservativeResize(3, 2 * buf.cols());  // grows rarely
        buf.col(deg++) = pos[j];
      });
      EllipsoidEstimate e = estimateCovarianceEllipsoid(pos[w], buf.leftCols(deg), o);
      const int i = caller(w);
      if (e.status != EllipsoidStatus::Degenerate) {
        if (orient_by_reference && e.ellipsoid.normal.dot(normals[i]) < 0.0) e.ellipsoid.flip();
        if (propagate) {
          nrm[w] = e.ellipsoid.normal;
          usable[w] = 1;
        }
      } else if (propagate) {
        nrm[w] = Eigen::Vector3d::Zero();
        usable[w] = 0;
      }
      sink.put(i, e);
    }
  }
  if (propagate) {
    NormalOrientationOptions orientation;
    orientation.seed = OrientationSeed::MaxZ;
    orientation.threads = o.threads;
    const std::vector<char> flipped = propagateNormalOrientation(nrm, usable, pos, graph, orientation).flipped;
    for (int w = 0; w < n; ++w)
      if (flipped[w]) sink.flip(caller(w));
  }
  if (graph_out) {
    graph.order = std::move(mo.order);
    *graph_out = std::move(graph);
  }
}

}  // namespace detail

std::vector<EllipsoidEstimate> estimateCovarianceEllipsoids(const std::vector<Eigen::Vector3d>& positions,
                                                            const std::vector<Eigen::Vector3d>& normals, int k,
                                                            const CovarianceEllipsoidOptions& o,
                                                            const std::vector<std::vector<int>>* knn,
                                                            NeighborGraph* graph_out) {
  detail::EstimateVectorSink sink(positions.size());
  SymmetricNeighborGraph graph;
  NeighborGraph lists;
  if (knn) lists = NeighborGraph::fromLists(*knn);
  detail::estimateCovarianceEllipsoids(positions, normals, k, o, knn ? &lists : nullptr, sink, graph_out ? &graph : nullptr);
  if (graph_out) *graph_out = NeighborGraph::fromLists(graph.toLists());
  return std::move(sink.out);
}

}  // namespace pss
