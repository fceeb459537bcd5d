// Trimming a patch by a closed curve drawn on it (seed Fig. 9.10); the steps are in trim.h.
#include <pss/cellcomplex/trim.h>
#include <pss/common/exceptions.h>
#include <pss/common/neighbor_graph.h>

#include "cell_grid.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <utility>

namespace pss {
namespace {

using V3 = Eigen::Vector3d;

[[noreturn]] void fail(const std::string& what) { throw InvalidInputError("trimPatch: " + what); }

std::string str(const V3& p) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "(%.6g, %.6g, %.6g)", p.x(), p.y(), p.z());
  return buf;
}

/** The closed polyline \a poly resampled at n points of equal arc length, the first at poly[0]. */
std::vector<V3> resampleClosed(const std::vector<V3>& poly, int n) {
  const std::size_t k = poly.size();
  std::vector<double> acc(k + 1, 0.0);
  for (std::size_t i = 0; i < k; ++i) acc[i + 1] = acc[i] + (poly[(i + 1) % k] - poly[i]).norm();
  const double length = acc[k];
  std::vector<V3> out;
  out.reserve(std::size_t(n));
  std::size_t seg = 0;
  for (int j = 0; j < n; ++j) {
    const double a = length * double(j) / double(n);
    while (seg + 1 < k && acc[seg + 1] <= a) ++seg;
    const double len = acc[seg + 1] - acc[seg];
    const double t = len > 0.0 ? (a - acc[seg]) / len : 0.0;
    out.push_back(poly[seg] + t * (poly[(seg + 1) % k] - poly[seg]));
  }
  return out;
}

double closedLength(const std::vector<V3>& poly) {
  double l = 0.0;
  for (std::size_t i = 0; i < poly.size(); ++i) l += (poly[(i + 1) % poly.size()] - poly[i]).norm();
  return l;
}

/** Median distance from a sample to its nearest other sample (0 for fewer than 2 samples or
 *  all coincident). */
double medianSpacing(const std::vector<V3>& points) {
  if (points.size() < 2) return 0.0;
  const NeighborGraph g = kNearestNeighborGraph(points, 1);
  std::vector<double> nn;
  nn.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double d = (points[std::size_t(*g.begin(i))] - points[i]).norm();
    if (d > 0.0) nn.push_back(d);
  }
  if (nn.empty()) return 0.0;
  std::nth_element(nn.begin(), nn.begin() + std::ptrdiff_t(nn.size() / 2), nn.end());
  return nn[nn.size() / 2];
}

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int i) {
    while (parent[std::size_t(i)] != i) i = parent[std::size_t(i)] = parent[std::size_t(parent[std::size_t(i)])];
    return i;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::size_t(std::max(a, b))] = std::min(a, b);  // the smaller root: a fixed outcome
  }
};

/** The projected curve: samples on the patch, its normals made consistent along it. */
struct SampledCurve {
  std::vector<V3> points, normals, tangents;
};

SampledCurve projectCurve(const CellComplex& cc, int patch, const std::vector<V3>& drawn, double spacing, double margin) {
  std::vector<V3> poly = drawn;
  SampledCurve out;
  for (int pass = 0; pass < 2; ++pass) {
    const double length = closedLength(poly);
    const double count = length / spacing;
    if (!(count <= 1e6))
      fail("the curve is " + std::to_string(length) + " long: over a million samples at spacing " + std::to_string(spacing));
    const int n = std::max(8, int(std::lround(count)));
    const std::vector<V3> samples = resampleClosed(poly, n);
    out.points.assign(samples.size(), V3::Zero());
    out.normals.assign(samples.size(), V3::Zero());
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const CellProjection r = cc.projectOntoCell(patch, samples[i]);
      if (r.status != PointStatus::Ok || r.cell != patch || !r.point.allFinite() || !r.normal.allFinite()) {
        std::string where = r.status == PointStatus::Ok && r.cell >= 0
                                ? "lands on cell " + std::to_string(r.cell) + ", a boundary " +
                                      (r.dim == 0 ? std::string("point") : std::string("curve")) + " of the patch (the curve leaves it)"
                                : "does not project onto the patch (" + std::string(toString(r.status)) + ")";
        fail("the curve's point " + str(samples[i]) + " " + where);
      }
      // projectOntoCell() names the patch for a point on its boundary too: the curve must keep
      // off the boundary cells (a trimming curve that touches them would meet them at a point
      // the complex does not know).
      for (int b : cc.cell(patch).boundary) {
        const CellProjection rb = cc.projectOntoCell(b, r.point);
        if (rb.status == PointStatus::Ok && (rb.point - r.point).norm() < margin)
          fail("the curve's point " + str(samples[i]) + " lands within " + std::to_string((rb.point - r.point).norm()) +
               " of cell " + std::to_string(b) + ", a boundary " + (cc.cell(b).dim == 0 ? "point" : "curve") +
               " of the patch (the curve leaves it or touches its boundary; keep it " + std::to_string(margin) + " away)");
      }
      out.points[i] = r.point;
      out.normals[i] = r.normal;
    }
    poly = out.points;
  }
  const std::size_t k = out.points.size();
  for (std::size_t i = 1; i < k; ++i)
    if (out.normals[i].dot(out.normals[i - 1]) < 0.0) out.normals[i] = -out.normals[i];
  if (out.normals[k - 1].dot(out.normals[0]) < 0.0)
    fail("the patch's normal flips going once along the curve (a non-orientable strip): its sides are not defined");
  out.tangents.resize(k);
  for (std::size_t i = 0; i < k; ++i) {
    const V3 d = out.points[(i + 1) % k] - out.points[(i + k - 1) % k];
    const double len = d.norm();
    if (!(len > 0.0)) fail("the curve's samples " + str(out.points[i]) + " coincide after projection onto the patch");
    out.tangents[i] = d / len;
  }
  return out;
}

/** Every cell in the closure of \a id (its boundary, recursively), \a id excluded. */
void closureOf(const std::vector<Cell>& cells, int id, std::vector<char>& in) {
  for (int b : cells[std::size_t(id)].boundary)
    if (!in[std::size_t(b)]) {
      in[std::size_t(b)] = 1;
      closureOf(cells, b, in);
    }
}

}  // namespace

CellComplex trimPatch(const CellComplex& complex, int patch, const Eigen::Ref<const Eigen::Matrix3Xd>& curve,
                      const TrimOptions& options, TrimInfo* info) {
  if (patch < 0 || patch >= complex.size())
    fail("patch id " + std::to_string(patch) + " out of range [0, " + std::to_string(complex.size()) + ")");
  if (complex.cell(patch).dim != 2)
    fail("cell " + std::to_string(patch) + " is a " + std::to_string(complex.cell(patch).dim) + "-cell, not a patch");
  if (!(options.spacing >= 0.0) || !std::isfinite(options.spacing)) fail("the spacing must be finite and >= 0");
  if (!(options.h_factor > 0.0) || !std::isfinite(options.h_factor)) fail("h_factor must be finite and > 0");
  if (curve.cols() < 3) fail("the curve needs at least 3 points (got " + std::to_string(curve.cols()) + ")");
  std::vector<V3> drawn;
  for (Eigen::Index i = 0; i < curve.cols(); ++i) {
    const V3 p = curve.col(i);
    if (!p.allFinite()) fail("the curve's point " + std::to_string(i) + " is not finite");
    if (drawn.empty() || (p - drawn.back()).squaredNorm() > 0.0) drawn.push_back(p);
  }
  if (drawn.size() > 1 && (drawn.back() - drawn.front()).squaredNorm() == 0.0) drawn.pop_back();  // closed as given
  if (drawn.size() < 3 || !(closedLength(drawn) > 0.0)) fail("the curve has fewer than 3 distinct points");

  const CellComplex* cc = &complex;
  CellComplex built_copy;
  if (!complex.built()) {
    built_copy = complex;
    built_copy.build();
    cc = &built_copy;
  }
  const Cell& pc = cc->cell(patch);
  std::vector<V3> ps(pc.samples.size());
  for (std::size_t i = 0; i < ps.size(); ++i) ps[i] = pc.samples[i].position;
  double patch_spacing = medianSpacing(ps);
  if (!(patch_spacing > 0.0)) patch_spacing = pc.h / 2.5;
  const double s = options.spacing > 0.0 ? options.spacing : patch_spacing;

  const SampledCurve sc = projectCurve(*cc, patch, drawn, s, 0.5 * patch_spacing);
  const std::size_t k = sc.points.size();
  const double s_used = closedLength(sc.points) / double(k);

  // Step 3: the sides of the curve.
  const double r = std::max(2.0 * patch_spacing, 1.25 * s_used);
  const double w = 0.75 * r;
  if (!detail::CellGrid::fits(ps, r) || !detail::CellGrid::fits(sc.points, 2.0 * w))
    fail("patch " + std::to_string(patch) + " spans more than 2^21 neighbour radii (" + std::to_string(r) +
         ") of its samples: its samples are too unevenly spread to split");
  const detail::CellGrid curve_grid(sc.points, 2.0 * w);
  const std::size_t n = ps.size();
  std::vector<int> nearest(n, -1);
  std::vector<double> nearest_d2(n, std::numeric_limits<double>::infinity());
  std::vector<signed char> sign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    curve_grid.forEachInBall(ps[i], [&](int j, double d2) {
      if (d2 < nearest_d2[i]) {
        nearest_d2[i] = d2;
        nearest[i] = j;
      }
    });
    if (nearest[i] >= 0) {
      const std::size_t j = std::size_t(nearest[i]);
      sign[i] = sc.normals[j].cross(sc.tangents[j]).dot(ps[i] - sc.points[j]) >= 0.0 ? 1 : -1;
    }
  }
  // Samples closer to the curve (the polyline through its samples) than half the patch's
  // spacing belong to neither side: one on the curve, or just beyond it where the curve's own
  // bias moves it, would draw the centroid of a query beyond the curve across it, and the
  // half-space (9.4) would turn round there. complexFromMesh() likewise keeps only vertices off
  // the sharp edges.
  const double near_dist = 0.5 * patch_spacing;
  std::vector<char> dropped(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (nearest[i] < 0) continue;
    const std::size_t j = std::size_t(nearest[i]);
    double d = std::sqrt(nearest_d2[i]);
    for (const std::size_t o : {(j + k - 1) % k, (j + 1) % k}) {
      const V3 e = sc.points[o] - sc.points[j];
      const double t = std::clamp(e.dot(ps[i] - sc.points[j]) / e.squaredNorm(), 0.0, 1.0);
      d = std::min(d, (ps[i] - (sc.points[j] + t * e)).norm());
    }
    dropped[i] = d < near_dist;
  }
  const double w2 = w * w;
  UnionFind groups(n);
  {
    const detail::CellGrid sample_grid(ps, r);
    for (std::size_t i = 0; i < n; ++i) {
      if (nearest_d2[i] < w2) continue;
      sample_grid.forEachInBall(ps[i], [&](int j, double) {
        if (nearest_d2[std::size_t(j)] >= w2) groups.unite(int(i), j);
      });
    }
  }
  std::vector<long> vote(n, 0);  // per group root: the sum of the signs of its samples next to the band
  for (std::size_t i = 0; i < n; ++i)
    if (nearest_d2[i] >= w2 && nearest[i] >= 0) vote[std::size_t(groups.find(int(i)))] += sign[i];
  std::vector<signed char> side(n, 0);  // +1 or -1
  for (std::size_t i = 0; i < n; ++i) {
    if (nearest_d2[i] < w2) {
      side[i] = sign[i];
    } else {
      const long v = vote[std::size_t(groups.find(int(i)))];
      side[i] = v > 0 ? 1 : v < 0 ? -1 : 0;  // 0: a group that never comes near the curve, decided below
    }
  }

  // Which side is the inside.
  std::vector<char> closure(std::size_t(cc->size()), 0);
  closureOf(cc->cells(), patch, closure);
  long count_pos = 0, count_neg = 0;
  for (signed char v : side) count_pos += v > 0, count_neg += v < 0;
  int inside = 0;
  auto sideOfNearest = [&](const V3& y) {
    double best = std::numeric_limits<double>::infinity();
    int side_best = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (side[i] == 0) continue;
      const double d2 = (ps[i] - y).squaredNorm();
      if (d2 < best) {
        best = d2;
        side_best = side[i];
      }
    }
    return std::make_pair(best, side_best);
  };
  if (options.inside_hint.allFinite()) {
    inside = sideOfNearest(options.inside_hint).second;
  } else {
    // The patch sample nearest to a sample of its boundary cells: within the patch's h through
    // a grid (the patch's own samples reach its boundary), else by a scan.
    double best = std::numeric_limits<double>::infinity();
    int outside = 0;
    const detail::CellGrid patch_grid(ps, pc.h);
    for (int pass = 0; pass < 2 && outside == 0; ++pass)
      for (int b = 0; b < cc->size(); ++b) {
        if (!closure[std::size_t(b)]) continue;
        for (const CellSample& q : cc->cell(b).samples) {
          if (pass == 0) {
            patch_grid.forEachInBall(q.position, [&](int i, double d2) {
              if (side[std::size_t(i)] != 0 && d2 < best) {
                best = d2;
                outside = side[std::size_t(i)];
              }
            });
          } else {
            const auto hit = sideOfNearest(q.position);
            if (hit.first < best) {
              best = hit.first;
              outside = hit.second;
            }
          }
        }
      }
    inside = outside != 0 ? -outside : (count_pos < count_neg ? 1 : -1);
  }
  if (inside == 0) inside = 1;
  std::vector<CellSample> in_samples, out_samples;
  for (std::size_t i = 0; i < n; ++i)
    if (!dropped[i]) (side[i] == inside ? in_samples : out_samples).push_back(pc.samples[i]);

  const bool keep_in = options.keep != TrimKeep::Outside, keep_out = options.keep != TrimKeep::Inside;
  if (keep_in && in_samples.size() < 3)
    fail("the inside of the curve holds " + std::to_string(in_samples.size()) + " samples of patch " + std::to_string(patch) +
         " (at least 3 are needed)");
  if (keep_out && out_samples.size() < 3)
    fail("the outside of the curve holds " + std::to_string(out_samples.size()) + " samples of patch " + std::to_string(patch) +
         " (at least 3 are needed)");

  // Step 4: the new complex.
  std::vector<Cell> cells = cc->cells();
  Cell trim_curve;
  trim_curve.dim = 1;
  trim_curve.closed = true;
  trim_curve.h = std::max(options.h_factor * s_used, pc.h);
  for (std::size_t i = 0; i < k; ++i) trim_curve.samples.emplace_back(sc.points[i], sc.normals[i]);
  const int curve_id = int(cells.size());
  cells.push_back(std::move(trim_curve));
  Cell& target = cells[std::size_t(patch)];
  target.closed = false;
  int inside_patch = -1;
  if (options.keep == TrimKeep::Inside) {
    target.samples = std::move(in_samples);
    target.boundary = {curve_id};
  } else {
    target.samples = std::move(out_samples);
    target.boundary.push_back(curve_id);
    if (options.keep == TrimKeep::Both) {
      Cell part;
      part.dim = 2;
      part.h = pc.h;
      part.samples = std::move(in_samples);
      part.boundary = {curve_id};
      inside_patch = int(cells.size());
      cells.push_back(std::move(part));
    }
  }

  // Remove the cells of the old closure that nothing refers to any more (Inside only).
  std::vector<char> removed(cells.size(), 0);
  if (options.keep == TrimKeep::Inside) {
    for (bool changed = true; changed;) {
      changed = false;
      std::vector<int> refs(cells.size(), 0);
      for (std::size_t c = 0; c < cells.size(); ++c)
        if (!removed[c])
          for (int b : cells[c].boundary) ++refs[std::size_t(b)];
      for (std::size_t c = 0; c < closure.size(); ++c)
        if (closure[c] && !removed[c] && refs[c] == 0) removed[c] = changed = 1;
    }
  }
  std::vector<int> new_id(cells.size(), -1);
  int next = 0;
  for (std::size_t c = 0; c < cells.size(); ++c)
    if (!removed[c]) new_id[c] = next++;
  CellComplex result;
  for (std::size_t c = 0; c < cells.size(); ++c) {
    if (removed[c]) continue;
    Cell cell = std::move(cells[c]);
    for (int& b : cell.boundary) b = new_id[std::size_t(b)];
    result.addCell(std::move(cell));
  }
  result.setOptions(cc->options());
  result.build();
  if (info) {
    info->curve = new_id[std::size_t(curve_id)];
    info->patch = new_id[std::size_t(patch)];
    info->inside_patch = inside_patch >= 0 ? new_id[std::size_t(inside_patch)] : -1;
    info->curve_samples = int(k);
    info->inside_samples = 0;
    info->outside_samples = 0;
    info->dropped_samples = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (dropped[i]) ++info->dropped_samples;
      else if (side[i] == inside) ++info->inside_samples;
      else ++info->outside_samples;
    }
    info->spacing = s_used;
    info->new_id.assign(new_id.begin(), new_id.begin() + cc->size());
  }
  return result;
}

}  // namespace pss
