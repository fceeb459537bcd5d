// Distances of a compared cloud to a reference cloud, mesh or point set surface, and their
// statistics (pss/surface/distance.h).
#include <pss/surface/distance.h>

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/surface/bounding_volume_hierarchy.h>

#include <pcl/conversions.h>
#include <pcl/point_types.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

namespace pss {
namespace distance {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::int64_t kBlock = 64;  // points per parallel work item (and per surface workspace)
constexpr int kLeafSize = 4;          // points or triangles per leaf of the hierarchy

bool finite(const Eigen::Vector3d& p) { return p.allFinite(); }

/** The closest point to p on the segment [a, b] (a point when a = b). */
Eigen::Vector3d closestOnSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  if (!(len2 > 0.0)) return a;
  const double t = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return a + t * ab;
}

/** The hierarchy of pss::BoundingVolumeHierarchy (median splits, depth-first nodes) with
 *  tight double boxes of its own: the hierarchy pads its float boxes for rays by a fraction of
 *  the whole extent, which a stray far point makes large enough to defeat any pruning. */
class NearestTree {
public:
  NearestTree(const std::vector<Eigen::Vector3d>& lo, const std::vector<Eigen::Vector3d>& hi) {
    bvh_.build(lo, hi, kLeafSize);
    const auto& nodes = bvh_.nodes();
    lo_.resize(nodes.size());
    hi_.resize(nodes.size());
    // Children come after their parent in the depth-first array: fill from the back.
    for (std::size_t n = nodes.size(); n-- > 0;) {
      const BoundingVolumeHierarchy::Node& node = nodes[n];
      if (node.leaf()) {
        lo_[n] = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
        hi_[n] = -lo_[n];
        for (std::uint32_t k = node.first; k < node.first + node.count; ++k) {
          lo_[n] = lo_[n].cwiseMin(lo[bvh_.order()[k]]);
          hi_[n] = hi_[n].cwiseMax(hi[bvh_.order()[k]]);
        }
      } else {
        lo_[n] = lo_[n + 1].cwiseMin(lo_[node.first]);
        hi_[n] = hi_[n + 1].cwiseMax(hi_[node.first]);
      }
    }
  }

  /** The smallest dist2(item) over all items (input indices): depth-first, nearer child
   *  first, skipping every box no nearer than the best found. Exact: only boxes that cannot
   *  hold anything nearer are skipped. */
  template <typename Dist2>
  double nearest(const Eigen::Vector3d& q, Dist2 dist2) const {
    const auto& nodes = bvh_.nodes();
    const auto& order = bvh_.order();
    double best = std::numeric_limits<double>::infinity();
    std::uint32_t stack[2 * BoundingVolumeHierarchy::kMaxDepth + 2];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const std::uint32_t n = stack[--top];
      if (!(boxDistance2(n, q) < best)) continue;
      const BoundingVolumeHierarchy::Node& node = nodes[n];
      if (node.leaf()) {
        for (std::uint32_t k = node.first; k < node.first + node.count; ++k) best = std::min(best, dist2(order[k]));
        continue;
      }
      const std::uint32_t left = n + 1, right = node.first;
      const double dl = boxDistance2(left, q), dr = boxDistance2(right, q);
      // Push the farther child first, so that the nearer one is searched first.
      const bool left_first = dl <= dr;
      const std::uint32_t far = left_first ? right : left, near = left_first ? left : right;
      if ((left_first ? dr : dl) < best) stack[top++] = far;
      if ((left_first ? dl : dr) < best) stack[top++] = near;
    }
    return best;
  }

private:
  /** Squared distance from \a q to the box of node \a n (0 inside). */
  double boxDistance2(std::uint32_t n, const Eigen::Vector3d& q) const {
    return (lo_[n] - q).cwiseMax(q - hi_[n]).cwiseMax(0.0).squaredNorm();
  }

  BoundingVolumeHierarchy bvh_;
  std::vector<Eigen::Vector3d> lo_, hi_;
};

/** Runs per(i) for every compared point in parallel blocks of kBlock, counting progress. */
template <typename Per>
void forEachBlock(std::int64_t n, const DistanceOptions& options, Per per) {
  const std::int64_t blocks = (n + kBlock - 1) / kBlock;
#pragma omp parallel for schedule(dynamic, 1) num_threads(pss::detail::threadCount(options.threads))
  for (std::int64_t b = 0; b < blocks; ++b) {
    const std::int64_t i0 = b * kBlock, i1 = std::min(n, i0 + kBlock);
    per(i0, i1);
    if (options.progress) options.progress->fetch_add(static_cast<std::size_t>(i1 - i0), std::memory_order_relaxed);
  }
}

}  // namespace

TriangleClosestPoint closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                            const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  TriangleClosestPoint r;
  const Eigen::Vector3d ab = b - a, ac = c - a;
  const Eigen::Vector3d n = ab.cross(ac);
  const double nn = n.squaredNorm();
  // A proper triangle (area not lost to rounding against its edge lengths): the foot point,
  // when inside. Barycentric weights as signed sub-areas over the whole area.
  if (nn > 1e-24 * ab.squaredNorm() * ac.squaredNorm() && nn > 0.0) {
    const Eigen::Vector3d foot = p - (n.dot(p - a) / nn) * n;
    const Eigen::Vector3d af = foot - a;
    const double wb = n.dot(af.cross(ac)) / nn;
    const double wc = n.dot(ab.cross(af)) / nn;
    if (wb >= 0.0 && wc >= 0.0 && wb + wc <= 1.0) {
      r.point = a + wb * ab + wc * ac;
      r.squared_distance = (p - r.point).squaredNorm();
      return r;
    }
  }
  r.point = closestOnSegment(p, a, b);
  r.squared_distance = (p - r.point).squaredNorm();
  for (const Eigen::Vector3d& q : {closestOnSegment(p, b, c), closestOnSegment(p, c, a)}) {
    const double d2 = (p - q).squaredNorm();
    if (d2 < r.squared_distance) {
      r.squared_distance = d2;
      r.point = q;
    }
  }
  return r;
}

double pointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                             const Eigen::Vector3d& c) {
  return std::sqrt(closestPointOnTriangle(p, a, b, c).squared_distance);
}

std::vector<double> cloudToCloud(const Eigen::Ref<const Eigen::Matrix3Xd>& reference,
                                 const Eigen::Ref<const Eigen::Matrix3Xd>& compared, const DistanceOptions& options) {
  std::vector<Eigen::Vector3d> points;
  std::vector<int> ids;
  for (Eigen::Index i = 0; i < reference.cols(); ++i)
    if (finite(reference.col(i))) {
      points.push_back(reference.col(i));
      ids.push_back(static_cast<int>(i));
    }
  if (points.empty())
    throw InvalidInputError("pss::distance::cloudToCloud: the reference has no finite point (of " +
                            std::to_string(reference.cols()) + ")");
  const NearestTree tree(points, points);
  std::vector<double> out(static_cast<std::size_t>(compared.cols()), kNaN);
  forEachBlock(compared.cols(), options, [&](std::int64_t i0, std::int64_t i1) {
    for (std::int64_t i = i0; i < i1; ++i) {
      const Eigen::Vector3d q = compared.col(i);
      if (!finite(q)) continue;
      out[i] = std::sqrt(tree.nearest(q, [&](std::uint32_t k) { return (reference.col(ids[k]) - q).squaredNorm(); }));
    }
  });
  return out;
}

std::vector<double> cloudToMesh(const Eigen::Ref<const Eigen::Matrix3Xd>& vertices,
                                const Eigen::Ref<const Eigen::Matrix3Xi>& triangles,
                                const Eigen::Ref<const Eigen::Matrix3Xd>& compared, const DistanceOptions& options) {
  std::vector<Eigen::Vector3d> lo, hi;
  std::vector<int> ids;
  for (Eigen::Index t = 0; t < triangles.cols(); ++t) {
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const int v = triangles(k, t);
      if (v < 0 || v >= vertices.cols())
        throw InvalidInputError("pss::distance::cloudToMesh: triangle " + std::to_string(t) + " has vertex index " +
                                std::to_string(v) + " (the mesh has " + std::to_string(vertices.cols()) +
                                " vertices)");
      ok = ok && finite(vertices.col(v));
    }
    if (!ok) continue;
    const Eigen::Vector3d a = vertices.col(triangles(0, t)), b = vertices.col(triangles(1, t)),
                          c = vertices.col(triangles(2, t));
    lo.push_back(a.cwiseMin(b).cwiseMin(c));
    hi.push_back(a.cwiseMax(b).cwiseMax(c));
    ids.push_back(static_cast<int>(t));
  }
  if (ids.empty())
    throw InvalidInputError("pss::distance::cloudToMesh: the mesh has no triangle with finite corners (of " +
                            std::to_string(triangles.cols()) + ")");
  const NearestTree tree(lo, hi);
  std::vector<double> out(static_cast<std::size_t>(compared.cols()), kNaN);
  forEachBlock(compared.cols(), options, [&](std::int64_t i0, std::int64_t i1) {
    for (std::int64_t i = i0; i < i1; ++i) {
      const Eigen::Vector3d q = compared.col(i);
      if (!finite(q)) continue;
      out[i] = std::sqrt(tree.nearest(q, [&](std::uint32_t k) {
        const int t = ids[k];
        return closestPointOnTriangle(q, vertices.col(triangles(0, t)), vertices.col(triangles(1, t)),
                                      vertices.col(triangles(2, t)))
            .squared_distance;
      }));
    }
  });
  return out;
}

void meshTriangles(const pcl::PolygonMesh& mesh, Eigen::Matrix3Xd& vertices, Eigen::Matrix3Xi& triangles) {
  for (const char* name : {"x", "y", "z"})
    if (std::none_of(mesh.cloud.fields.begin(), mesh.cloud.fields.end(),
                     [&](const pcl::PCLPointField& f) { return f.name == name; }))
      throw InvalidInputError(std::string("pss::distance::meshTriangles: the mesh's cloud has no field ") + name);
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::fromPCLPointCloud2(mesh.cloud, cloud);
  vertices = positionsOf(cloud);
  std::vector<Eigen::Vector3i> tris;
  for (std::size_t p = 0; p < mesh.polygons.size(); ++p) {
    const std::vector<pcl::index_t>& v = mesh.polygons[p].vertices;
    for (const pcl::index_t i : v)
      if (i < 0 || static_cast<std::size_t>(i) >= cloud.size())
        throw InvalidInputError("pss::distance::meshTriangles: polygon " + std::to_string(p) + " has vertex index " +
                                std::to_string(i) + " (the mesh has " + std::to_string(cloud.size()) + " vertices)");
    for (std::size_t k = 2; k < v.size(); ++k)
      tris.emplace_back(static_cast<int>(v[0]), static_cast<int>(v[k - 1]), static_cast<int>(v[k]));
  }
  triangles.resize(3, static_cast<Eigen::Index>(tris.size()));
  for (std::size_t k = 0; k < tris.size(); ++k) triangles.col(static_cast<Eigen::Index>(k)) = tris[k];
}

std::vector<double> cloudToMesh(const pcl::PolygonMesh& mesh, const Eigen::Ref<const Eigen::Matrix3Xd>& compared,
                                const DistanceOptions& options) {
  Eigen::Matrix3Xd vertices;
  Eigen::Matrix3Xi triangles;
  meshTriangles(mesh, vertices, triangles);
  return cloudToMesh(vertices, triangles, compared, options);
}

std::vector<double> cloudToSurface(const PointSetSurface& surface, const Eigen::Ref<const Eigen::Matrix3Xd>& compared,
                                   const ProjectionOptions& projection, const DistanceOptions& options,
                                   std::vector<PointStatus>* status) {
  std::vector<double> out(static_cast<std::size_t>(compared.cols()), kNaN);
  if (status) status->assign(out.size(), PointStatus::InvalidInput);
  forEachBlock(compared.cols(), options, [&](std::int64_t i0, std::int64_t i1) {
    // A workspace per block, fresh at the block's start: the same blocks for any thread count.
    PointSetSurface::Neighborhood nb;
    for (std::int64_t i = i0; i < i1; ++i) {
      const Eigen::Vector3d q = compared.col(i);
      if (!finite(q)) continue;
      const ProjectionResult r = surface.project(q, projection, nb);
      if (status) (*status)[i] = r.status;
      if (r.ok() && r.point.allFinite()) out[i] = (r.point - q).norm();
    }
  });
  return out;
}

double percentileOfSorted(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const double rank = std::clamp(q, 0.0, 100.0) / 100.0 * static_cast<double>(sorted.size() - 1);
  const std::size_t k = static_cast<std::size_t>(std::floor(rank));
  if (k + 1 >= sorted.size()) return sorted.back();
  const double f = rank - static_cast<double>(k);
  return sorted[k] + f * (sorted[k + 1] - sorted[k]);
}

DistanceStatistics summarize(const std::vector<double>& distances) {
  DistanceStatistics s;
  s.count = distances.size();
  std::vector<double> sorted;
  sorted.reserve(distances.size());
  double sum = 0.0, sum2 = 0.0;
  for (double d : distances) {
    if (!std::isfinite(d)) {
      ++s.invalid;
      continue;
    }
    sorted.push_back(d);
    sum += d;
    sum2 += d * d;
  }
  if (sorted.empty()) return s;
  std::sort(sorted.begin(), sorted.end());
  const double n = static_cast<double>(sorted.size());
  s.mean = sum / n;
  s.rms = std::sqrt(sum2 / n);
  s.min = sorted.front();
  s.max = sorted.back();
  s.p50 = percentileOfSorted(sorted, 50);
  s.p90 = percentileOfSorted(sorted, 90);
  s.p95 = percentileOfSorted(sorted, 95);
  s.p99 = percentileOfSorted(sorted, 99);
  return s;
}

Histogram histogram(const std::vector<double>& values, double lo, double hi, int bins) {
  if (bins < 1) throw InvalidInputError("pss::distance::histogram: bins " + std::to_string(bins) + " must be at least 1");
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi))
    throw InvalidInputError("pss::distance::histogram: the range [" + std::to_string(lo) + ", " + std::to_string(hi) +
                            "] is empty or not finite");
  Histogram h;
  h.lo = lo;
  h.hi = hi;
  h.counts.assign(static_cast<std::size_t>(bins), 0);
  const double scale = bins / (hi - lo);
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    if (v < lo) {
      ++h.below;
    } else if (v > hi) {
      ++h.above;
    } else {
      const int b = std::min(static_cast<int>((v - lo) * scale), bins - 1);
      ++h.counts[static_cast<std::size_t>(b)];
    }
  }
  return h;
}

}  // namespace distance
}  // namespace pss
