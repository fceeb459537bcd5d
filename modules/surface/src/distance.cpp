// Distances of a compared cloud to a reference cloud, mesh or point set surface, and their
// statistics (pss/surface/distance.h).
#include <pss/surface/distance.h>

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>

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

bool finite(const Eigen::Vector3d& p) { return p.allFinite(); }

/** The closest point to p on the segment [a, b] (a point when a = b). */
Eigen::Vector3d closestOnSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  if (!(len2 > 0.0)) return a;
  const double t = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return a + t * ab;
}

/** A uniform grid of cells over axis-aligned boxes of items (points or triangles): each item
 *  is listed in every cell its box touches (compressed rows: start_[cell] .. start_[cell+1]). */
class CellGrid {
public:
  /** \a boxes: 6 x n (min x y z, max x y z) of the items to insert; \a min_cell a lower
   *  bound of the cell size (the typical item size for triangles). */
  void build(const std::vector<Eigen::Matrix<double, 6, 1>>& boxes, const std::vector<int>& ids, double min_cell) {
    lo_ = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo_;
    for (const auto& b : boxes) {
      lo_ = lo_.cwiseMin(b.head<3>());
      hi = hi.cwiseMax(b.tail<3>());
    }
    const Eigen::Vector3d extent = hi - lo_;
    const double n = static_cast<double>(boxes.size());
    // The cell size that gives about one cell per item (cells(h) falls with h; bisection in
    // log space), capped so that the grid stays small for any data.
    const double largest = std::max(extent.maxCoeff(), 1e-300);
    auto cells = [&](double h) {
      double c = 1.0;
      for (int a = 0; a < 3; ++a) c *= std::floor(extent[a] / h) + 1.0;
      return c;
    };
    const double target = std::min(std::max(n, 1.0), 1.0 * (1 << 24));
    double h_lo = largest * 1e-7, h_hi = largest * 2.0;
    for (int it = 0; it < 60; ++it) {
      const double mid = std::sqrt(h_lo * h_hi);
      (cells(mid) > target ? h_lo : h_hi) = mid;
    }
    h_ = std::max(h_hi, min_cell);
    if (!(h_ > 0.0)) h_ = 1.0;
    inv_h_ = 1.0 / h_;
    for (int a = 0; a < 3; ++a) dims_[a] = static_cast<int>(std::floor(extent[a] * inv_h_)) + 1;
    const std::size_t total = static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2];
    start_.assign(total + 1, 0);
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<std::size_t> fill;
      if (pass == 1) {
        for (std::size_t c = 0; c < total; ++c) start_[c + 1] += start_[c];
        items_.resize(start_[total]);
        fill.assign(start_.begin(), start_.end() - 1);
      }
      for (std::size_t i = 0; i < boxes.size(); ++i) {
        const Eigen::Vector3i c0 = cellOf(boxes[i].head<3>()), c1 = cellOf(boxes[i].tail<3>());
        for (int z = c0[2]; z <= c1[2]; ++z)
          for (int y = c0[1]; y <= c1[1]; ++y)
            for (int x = c0[0]; x <= c1[0]; ++x) {
              const std::size_t c = index(x, y, z);
              if (pass == 0)
                ++start_[c + 1];
              else
                items_[fill[c]++] = ids[i];
            }
      }
    }
  }

  /** The smallest value of dist2(item) over all items (and that item, -1 when there is none):
   *  rings of cells around the query's cell, until the ring box holds every cell or no cell
   *  outside it can be nearer than the best found. */
  template <typename Dist2>
  double nearest(const Eigen::Vector3d& q, Dist2 dist2, int* best_item = nullptr) const {
    // Clamping onto the grid's box moves q no farther from any item (the box is convex and
    // holds the items), so bounds measured from the clamped point are valid for q.
    const Eigen::Vector3d hi = lo_ + h_ * dims_.cast<double>();
    const Eigen::Vector3d qc = q.cwiseMax(lo_).cwiseMin(hi);
    const Eigen::Vector3i c = cellOf(qc);
    double best = std::numeric_limits<double>::infinity();
    int best_id = -1;
    const int max_ring = dims_.maxCoeff();
    for (int r = 0; r <= max_ring; ++r) {
      const int z0 = std::max(c[2] - r, 0), z1 = std::min(c[2] + r, dims_[2] - 1);
      const int y0 = std::max(c[1] - r, 0), y1 = std::min(c[1] + r, dims_[1] - 1);
      const int x0 = std::max(c[0] - r, 0), x1 = std::min(c[0] + r, dims_[0] - 1);
      for (int z = z0; z <= z1; ++z)
        for (int y = y0; y <= y1; ++y) {
          // On a face of the ring box every cell of the row is in the ring, else its two ends.
          const bool face = std::abs(z - c[2]) == r || std::abs(y - c[1]) == r;
          auto visit = [&](int x) {
            const std::size_t cell = index(x, y, z);
            for (std::size_t k = start_[cell]; k < start_[cell + 1]; ++k) {
              const int id = items_[k];
              const double d2 = dist2(id);
              if (d2 < best) {
                best = d2;
                best_id = id;
              }
            }
          };
          if (face) {
            for (int x = x0; x <= x1; ++x) visit(x);
          } else {
            if (c[0] - r >= 0) visit(c[0] - r);
            if (c[0] + r < dims_[0]) visit(c[0] + r);
          }
        }
      // Every unseen cell lies outside the ring box [c - r, c + r]: bound the distance from
      // qc to the box's faces on the sides where there are cells beyond it.
      double bound = std::numeric_limits<double>::infinity();
      for (int a = 0; a < 3; ++a) {
        if (c[a] - r > 0) bound = std::min(bound, qc[a] - (lo_[a] + h_ * (c[a] - r)));
        if (c[a] + r < dims_[a] - 1) bound = std::min(bound, lo_[a] + h_ * (c[a] + r + 1) - qc[a]);
      }
      if (bound == std::numeric_limits<double>::infinity()) break;  // every cell seen
      if (best <= bound * bound) break;
    }
    if (best_item) *best_item = best_id;
    return best;
  }

private:
  Eigen::Vector3i cellOf(const Eigen::Vector3d& p) const {
    Eigen::Vector3i c;
    for (int a = 0; a < 3; ++a)
      c[a] = std::clamp(static_cast<int>(std::floor((p[a] - lo_[a]) * inv_h_)), 0, dims_[a] - 1);
    return c;
  }
  std::size_t index(int x, int y, int z) const {
    return (static_cast<std::size_t>(z) * dims_[1] + y) * dims_[0] + x;
  }

  Eigen::Vector3d lo_ = Eigen::Vector3d::Zero();
  double h_ = 1.0, inv_h_ = 1.0;
  Eigen::Vector3i dims_ = Eigen::Vector3i::Ones();
  std::vector<std::size_t> start_;
  std::vector<int> items_;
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
  std::vector<Eigen::Matrix<double, 6, 1>> boxes;
  std::vector<int> ids;
  for (Eigen::Index i = 0; i < reference.cols(); ++i)
    if (finite(reference.col(i))) {
      Eigen::Matrix<double, 6, 1> b;
      b << reference.col(i), reference.col(i);
      boxes.push_back(b);
      ids.push_back(static_cast<int>(i));
    }
  if (boxes.empty())
    throw InvalidInputError("pss::distance::cloudToCloud: the reference has no finite point (of " +
                            std::to_string(reference.cols()) + ")");
  CellGrid grid;
  grid.build(boxes, ids, 0.0);
  std::vector<double> out(static_cast<std::size_t>(compared.cols()), kNaN);
  forEachBlock(compared.cols(), options, [&](std::int64_t i0, std::int64_t i1) {
    for (std::int64_t i = i0; i < i1; ++i) {
      const Eigen::Vector3d q = compared.col(i);
      if (!finite(q)) continue;
      out[i] = std::sqrt(grid.nearest(q, [&](int id) { return (reference.col(id) - q).squaredNorm(); }));
    }
  });
  return out;
}

std::vector<double> cloudToMesh(const Eigen::Ref<const Eigen::Matrix3Xd>& vertices,
                                const Eigen::Ref<const Eigen::Matrix3Xi>& triangles,
                                const Eigen::Ref<const Eigen::Matrix3Xd>& compared, const DistanceOptions& options) {
  std::vector<Eigen::Matrix<double, 6, 1>> boxes;
  std::vector<int> ids;
  std::vector<double> sizes;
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
    Eigen::Matrix<double, 6, 1> box;
    box << a.cwiseMin(b).cwiseMin(c), a.cwiseMax(b).cwiseMax(c);
    boxes.push_back(box);
    ids.push_back(static_cast<int>(t));
    sizes.push_back((box.tail<3>() - box.head<3>()).maxCoeff());
  }
  if (boxes.empty())
    throw InvalidInputError("pss::distance::cloudToMesh: the mesh has no triangle with finite corners (of " +
                            std::to_string(triangles.cols()) + ")");
  // Cells no smaller than a typical triangle, so that a triangle touches few cells.
  std::nth_element(sizes.begin(), sizes.begin() + sizes.size() / 2, sizes.end());
  CellGrid grid;
  grid.build(boxes, ids, sizes[sizes.size() / 2]);
  std::vector<double> out(static_cast<std::size_t>(compared.cols()), kNaN);
  forEachBlock(compared.cols(), options, [&](std::int64_t i0, std::int64_t i1) {
    for (std::int64_t i = i0; i < i1; ++i) {
      const Eigen::Vector3d q = compared.col(i);
      if (!finite(q)) continue;
      out[i] = std::sqrt(grid.nearest(q, [&](int t) {
        return closestPointOnTriangle(q, vertices.col(triangles(0, t)), vertices.col(triangles(1, t)),
                                      vertices.col(triangles(2, t)))
            .squared_distance;
      }));
    }
  });
  return out;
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
