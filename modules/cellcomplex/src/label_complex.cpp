// A cell complex from a labelled point cloud (label_complex.h): patches per label, curves
// and corners fitted where the label surfaces intersect.
#include <pss/cellcomplex/label_complex.h>
#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/neighbor_graph.h>
#include <pss/common/symmetric_eigen.h>

#include "cell_grid.h"
#include "complex_assembly.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <set>
#include <string>
#include <unordered_map>
#include <utility>

namespace pss {
namespace {

using V3 = Eigen::Vector3d;
const double kPi = 3.14159265358979323846;
const double kInf = std::numeric_limits<double>::infinity();

[[noreturn]] void fail(const std::string& what) { throw InvalidInputError("complexFromLabels: " + what); }

/** A local plane of a label surface at a query point. */
struct Plane {
  V3 c = V3::Zero(), n = V3::Zero();
  bool ok = false;
};

/** The point set surface of one label's points (math.md section 2, poly4 weights): the
 *  weighted centroid c(y) and the normal n(y) = e_max(sum w_i n_i n_i^T) of the point normals
 *  (variant (b1)). The normals, not the covariance of the positions, set the plane: next to
 *  a crease the support holds a strip of a few rows only, whose covariance is nearly that of
 *  a line under noise (its normal then swings about the strip); the point normals come from
 *  k neighbours each and are averaged. */
class LabelSurface {
public:
  LabelSurface(const std::vector<V3>& points, std::vector<V3> normals, double h)
      : grid_(points, h), wide_(points, 2.0 * h), normals_(std::move(normals)), h_(h) {}
  double h() const { return h_; }

  /** The plane at y with support h; where that holds fewer than 3 points (the tip of a
   *  narrow patch, where corners sit), with support 2 h. Not ok when that fails too or the
   *  frame is degenerate. */
  Plane fit(const V3& y) const {
    Plane p = fitWith(grid_, h_, y);
    return p.ok ? p : fitWith(wide_, 2.0 * h_, y);
  }

private:
  Plane fitWith(const detail::CellGrid& grid, double h, const V3& y) const {
    struct Entry {
      int i;
      double w;
    };
    std::vector<Entry> support;
    const double inv2 = 1.0 / (h * h);
    grid.forEachInBall(y, [&](int i, double d2) {
      const double s = 1.0 - d2 * inv2;
      const double w = s * s * s * s;
      if (w > 0.0) support.push_back({i, w});
    });
    return fitWeighted(grid.points(), support, y);
  }

  template <typename Support>
  Plane fitWeighted(const std::vector<V3>& p, const Support& support, const V3& y) const {
    Plane out;
    double W = 0.0;
    V3 m1 = V3::Zero();
    Eigen::Matrix3d nn = Eigen::Matrix3d::Zero();
    int count = 0;
    for (std::size_t k = 0; k < support.size(); ++k) {
      const double w = support[k].w;
      if (!(w > 0.0)) continue;
      const int i = support[k].i;
      const V3& n = normals_[std::size_t(i)];
      W += w;
      m1 += w * (p[std::size_t(i)] - y);
      nn.noalias() += w * n * n.transpose();
      ++count;
    }
    if (count < 3 || !(W > 0.0)) return out;
    const SymmetricEigen3 e = eigenSymmetric3(nn / W);
    const double trace = e.values.sum();
    if (!(trace > 0.0) || !(e.values(2) - e.values(1) > 1e-6 * trace)) return out;
    out.c = y + m1 / W;
    out.n = e.vectors.col(2);
    out.ok = out.c.allFinite() && out.n.allFinite();
    return out;
  }

  detail::CellGrid grid_, wide_;
  std::vector<V3> normals_;
  double h_;
};

/** A hash grid of points for the greedy thinning (inserts allowed). */
class DynamicGrid {
public:
  explicit DynamicGrid(double r) : r_(r), inv_(1.0 / r) {}
  bool anyWithin(const V3& y) const {
    const long x0 = cellOf(y(0)), y0 = cellOf(y(1)), z0 = cellOf(y(2));
    for (long dz = -1; dz <= 1; ++dz)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dx = -1; dx <= 1; ++dx) {
          auto it = cells_.find(key(x0 + dx, y0 + dy, z0 + dz));
          if (it == cells_.end()) continue;
          for (const V3& q : it->second)
            if ((q - y).squaredNorm() < r_ * r_) return true;
        }
    return false;
  }
  void insert(const V3& y) { cells_[key(cellOf(y(0)), cellOf(y(1)), cellOf(y(2)))].push_back(y); }

private:
  long cellOf(double v) const { return long(std::floor(v * inv_)); }
  static std::uint64_t key(long x, long y, long z) {
    const std::uint64_t m = (1u << 21) - 1;
    return (std::uint64_t(x) & m) | ((std::uint64_t(y) & m) << 21) | ((std::uint64_t(z) & m) << 42);
  }
  double r_, inv_;
  std::unordered_map<std::uint64_t, std::vector<V3>> cells_;
};

struct Corner {
  V3 p = V3::Zero();
  std::vector<int> labels;  // label indices, ascending; empty for a free end or a split point
  double s = 0.0;           // spacing
};

struct Piece {
  int pair = -1;
  int start = -1, end = -1;  // corner ids; -1 while free
  std::vector<V3> samples;
  bool closed = false;
};

double distanceToSegment(const V3& x, const V3& a, const V3& b) {
  const V3 d = b - a;
  const double l2 = d.squaredNorm();
  const double t = l2 > 0.0 ? std::clamp((x - a).dot(d) / l2, 0.0, 1.0) : 0.0;
  return (x - (a + t * d)).norm();
}

class Builder {
public:
  Builder(const Eigen::Ref<const Eigen::Matrix3Xd>& P, const std::vector<int>& labels,
          const Eigen::Ref<const Eigen::Matrix3Xd>& N, const LabelComplexOptions& o)
      : P_(P), N_(N), opt_(o) {
    checkOptions();
    const Eigen::Index n = P.cols();
    if (n == 0) fail("the cloud has no points");
    if (Eigen::Index(labels.size()) != n)
      fail(std::to_string(labels.size()) + " labels for " + std::to_string(n) + " points");
    if (N.cols() != 0 && N.cols() != n)
      fail(std::to_string(N.cols()) + " normals for " + std::to_string(n) + " points (give one per point or none)");
    for (Eigen::Index i = 0; i < n; ++i)
      if (!P.col(i).allFinite()) fail("point " + std::to_string(i) + " is not finite");
    for (Eigen::Index i = 0; i < N.cols(); ++i) {
      if (!N.col(i).allFinite()) fail("normal " + std::to_string(i) + " is not finite");
      if (!(N.col(i).norm() > 0.0)) fail("normal " + std::to_string(i) + " is zero");
    }
    threads_ = opt_.threads > 0 ? opt_.threads : omp_get_max_threads();
    std::vector<int> given(labels);
    if (opt_.smoothing_passes > 0) smoothLabels(given);
    std::map<int, int> count;
    for (int l : given) ++count[l];
    if (count.size() < 2)
      fail("the cloud has a single label (" + std::to_string(count.begin()->first) +
           "): a complex needs at least two labels meeting");
    for (const auto& [value, c] : count) {
      if (c < opt_.min_points)
        fail("label " + std::to_string(value) + " has " + std::to_string(c) + " points" +
             (relabelled_ > 0 ? " after the smoothing" : "") +
             " (at least min_points = " + std::to_string(opt_.min_points) + " are needed to fit its patch)");
      label_index_[value] = int(values_.size());
      values_.push_back(value);
    }
    point_label_.resize(std::size_t(n));
    members_.resize(values_.size());
    for (Eigen::Index i = 0; i < n; ++i) {
      const int l = label_index_[given[std::size_t(i)]];
      point_label_[std::size_t(i)] = l;
      members_[std::size_t(l)].push_back(int(i));
    }
  }

  CellComplex build(LabelComplexInfo* info) {
    perLabel();
    seedCurves();
    findCorners();
    assemblePieces();
    return assemble(info);
  }

private:
  void checkOptions() const {
    const LabelComplexOptions& o = opt_;
    if (!(o.h_factor > 0.0 && std::isfinite(o.h_factor))) fail("h_factor must be positive and finite");
    if (o.k_neighbors < 3) fail("k_neighbors must be at least 3, got " + std::to_string(o.k_neighbors));
    if (o.min_points < 4) fail("min_points must be at least 4, got " + std::to_string(o.min_points));
    if (!(o.meet_distance > 0.0 && std::isfinite(o.meet_distance))) fail("meet_distance must be positive and finite");
    if (!(o.curve_spacing > 0.0 && std::isfinite(o.curve_spacing))) fail("curve_spacing must be positive and finite");
    if (!(o.patch_clearance >= 0.0 && std::isfinite(o.patch_clearance)))
      fail("patch_clearance must be non-negative and finite");
    if (!(o.min_crease_angle_deg >= 0.0 && o.min_crease_angle_deg < 90.0))
      fail("min_crease_angle_deg must be in [0, 90)");
    if (!(o.corner_angle_deg > 0.0 && o.corner_angle_deg <= 180.0)) fail("corner_angle_deg must be in (0, 180]");
    if (o.max_iterations < 1) fail("max_iterations must be at least 1");
    if (o.threads < 0) fail("threads must not be negative");
    if (o.smoothing_passes < 0) fail("smoothing_passes must not be negative");
  }

  int labels() const { return int(values_.size()); }

  /** One thread for small work (a parallel region costs more than it saves there; the
   *  results are the same for any thread count). */
  int threadsFor(std::size_t items) const { return items < 4096 ? 1 : threads_; }

  /** Majority vote over each point and its k nearest neighbours (all labels), from the
   *  labels of the previous pass: a point takes a label only when that label is strictly
   *  more frequent than its own, ties to the smaller value. */
  void smoothLabels(std::vector<int>& labels) {
    std::vector<V3> pos(std::size_t(P_.cols()));
    for (Eigen::Index i = 0; i < P_.cols(); ++i) pos[std::size_t(i)] = P_.col(i);
    const int k = std::min(opt_.k_neighbors, int(pos.size()) - 1);
    if (k < 1) return;
    const NeighborGraph g = kNearestNeighborGraph(pos, k, threadsFor(pos.size()));
    for (int pass = 0; pass < opt_.smoothing_passes; ++pass) {
      std::vector<int> next(labels.size());
      long long changed = 0;
#pragma omp parallel for schedule(static) reduction(+ : changed) num_threads(threadsFor(labels.size()))
      for (long long i = 0; i < (long long)labels.size(); ++i) {
        std::vector<std::pair<int, int>> votes{{labels[std::size_t(i)], 1}};  // (label, count)
        for (const int* j = g.begin(std::size_t(i)); j != g.end(std::size_t(i)); ++j) {
          const int l = labels[std::size_t(*j)];
          bool found = false;
          for (auto& v : votes)
            if (v.first == l) {
              ++v.second;
              found = true;
            }
          if (!found) votes.push_back({l, 1});
        }
        int best = labels[std::size_t(i)], best_count = votes[0].second;
        for (const auto& v : votes)
          if (v.second > best_count || (v.second == best_count && v.first < best && best != labels[std::size_t(i)])) {
            best = v.first;
            best_count = v.second;
          }
        next[std::size_t(i)] = best;
        changed += best != labels[std::size_t(i)];
      }
      labels.swap(next);
      relabelled_ += int(changed);
      if (changed == 0) break;
    }
  }

  // Step 1: spacing, normals and surface per label.
  void perLabel() {
    const int L = labels();
    spacing_.resize(std::size_t(L));
    normals_.resize(std::size_t(P_.cols()));
    for (int l = 0; l < L; ++l) {
      const std::vector<int>& m = members_[std::size_t(l)];
      std::vector<V3> pos(m.size());
      for (std::size_t i = 0; i < m.size(); ++i) pos[i] = P_.col(m[i]);
      const int k = std::min(opt_.k_neighbors, int(m.size()) - 1);
      const NeighborGraph g = kNearestNeighborGraph(pos, k, threadsFor(pos.size()));
      std::vector<double> dk(m.size());
      for (std::size_t i = 0; i < m.size(); ++i) dk[i] = (pos[std::size_t(*(g.end(i) - 1))] - pos[i]).norm();
      std::nth_element(dk.begin(), dk.begin() + std::ptrdiff_t(dk.size() / 2), dk.end());
      double s = dk[dk.size() / 2] * std::sqrt(kPi / double(k));
      if (!(s > 0.0))
        fail("label " + std::to_string(values_[std::size_t(l)]) + " has repeated points only (spacing 0)");
      spacing_[std::size_t(l)] = s;
      const bool given = N_.cols() > 0;
#pragma omp parallel for schedule(static) num_threads(threadsFor(m.size()))
      for (long long i = 0; i < (long long)m.size(); ++i) {
        V3 n = V3::Zero();
        if (given) {
          n = N_.col(m[std::size_t(i)]).normalized();
        } else {
          V3 mean = pos[std::size_t(i)];
          for (const int* j = g.begin(std::size_t(i)); j != g.end(std::size_t(i)); ++j) mean += pos[std::size_t(*j)];
          mean /= double(g.degree(std::size_t(i)) + 1);
          Eigen::Matrix3d c = (pos[std::size_t(i)] - mean) * (pos[std::size_t(i)] - mean).transpose();
          for (const int* j = g.begin(std::size_t(i)); j != g.end(std::size_t(i)); ++j)
            c += (pos[std::size_t(*j)] - mean) * (pos[std::size_t(*j)] - mean).transpose();
          const SymmetricEigen3 e = eigenSymmetric3(c);
          if (e.values(1) - e.values(0) > 1e-9 * e.values.sum()) n = e.vectors.col(0);
        }
        normals_[std::size_t(m[std::size_t(i)])] = n;
      }
      std::vector<V3> own(m.size());
      for (std::size_t i = 0; i < m.size(); ++i) own[i] = normals_[std::size_t(m[i])];
      surfaces_.emplace_back(pos, std::move(own), opt_.h_factor * s);
    }
    // Per label: its points in a grid of radius meet_distance x s_L and their box grown by
    // that radius (each label is searched at its own scale: one sparse label does not make
    // every query wide).
    for (int l = 0; l < L; ++l) {
      const std::vector<int>& m = members_[std::size_t(l)];
      std::vector<V3> pos(m.size());
      V3 lo = V3::Constant(kInf), hi = V3::Constant(-kInf);
      for (std::size_t i = 0; i < m.size(); ++i) {
        pos[i] = P_.col(m[i]);
        lo = lo.cwiseMin(pos[i]);
        hi = hi.cwiseMax(pos[i]);
      }
      const double r = opt_.meet_distance * spacing_[std::size_t(l)];
      meet_grids_.push_back(std::make_unique<detail::CellGrid>(pos, r));
      meet_lo_.push_back(lo - V3::Constant(r));
      meet_hi_.push_back(hi + V3::Constant(r));
    }
  }

  double pairSpacing(int pair) const {
    return std::max(spacing_[std::size_t(pairs_[std::size_t(pair)][0])],
                    spacing_[std::size_t(pairs_[std::size_t(pair)][1])]);
  }

  /** Moves y to the intersection of the surfaces of \a labs (2: the line step; more: the
   *  least-squares point of their planes). False when a fit fails or it does not converge. */
  bool converge(const std::vector<int>& labs, V3& y, double s) const {
    const double cos_min = std::cos(opt_.min_crease_angle_deg * kPi / 180.0);
    const double tol = 1e-12 * opt_.h_factor * s;
    std::vector<Plane> planes(labs.size());
    for (int it = 0; it < opt_.max_iterations; ++it) {
      for (std::size_t k = 0; k < labs.size(); ++k) {
        planes[k] = surfaces_[std::size_t(labs[k])].fit(y);
        if (!planes[k].ok) return false;
      }
      V3 next;
      if (labs.size() == 2) {
        const Plane &a = planes[0], &b = planes[1];
        const double g = a.n.dot(b.n);
        const double ra = a.n.dot(a.c - y), rb = b.n.dot(b.c - y);
        if (std::abs(g) > cos_min) {
          next = y + 0.5 * (ra * a.n + rb * b.n);  // tangent join: mean of the two projections
        } else {
          const double det = 1.0 - g * g;
          next = y + ((ra - g * rb) / det) * a.n + ((rb - g * ra) / det) * b.n;
        }
      } else {
        Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
        V3 r = V3::Zero();
        for (const Plane& p : planes) {
          M += p.n * p.n.transpose();
          r += p.n * p.n.dot(p.c - y);
        }
        const SymmetricEigen3 e = eigenSymmetric3(M);
        const double floor = (1.0 - cos_min) * e.values(2);
        V3 step = V3::Zero();
        for (int k = 0; k < 3; ++k)
          if (e.values(k) > floor && e.values(k) > 0.0)
            step += e.vectors.col(k) * (e.vectors.col(k).dot(r) / e.values(k));
        next = y + step;
      }
      if (!next.allFinite()) return false;
      const double moved = (next - y).norm();
      y = next;
      if (moved <= tol) return true;
    }
    return false;
  }

  // Step 2: seeds where two labels meet, moved onto the intersection, thinned.
  void seedCurves() {
    const Eigen::Index n = P_.cols();
    std::map<std::pair<int, int>, int> pair_id;
    std::vector<std::pair<int, V3>> seeds;  // (pair, position), in point order
    const double meet = opt_.meet_distance;
    std::vector<std::pair<int, std::pair<double, int>>> nearest;  // (label, (d2, point))
    for (Eigen::Index i = 0; i < n; ++i) {
      const int a = point_label_[std::size_t(i)];
      nearest.clear();
      const V3 x = P_.col(i);
      // Label b is searched from the points of the denser label of the pair (ties: the
      // smaller index), within meet_distance x the larger spacing: its own grid radius.
      for (int b = 0; b < labels(); ++b) {
        const double sa = spacing_[std::size_t(a)], sb = spacing_[std::size_t(b)];
        if (b == a || sb < sa || (sb == sa && b < a)) continue;
        if ((x.array() < meet_lo_[std::size_t(b)].array()).any() ||
            (x.array() > meet_hi_[std::size_t(b)].array()).any())
          continue;
        std::pair<double, int> best(kInf, -1);
        const std::vector<int>& mb = members_[std::size_t(b)];
        meet_grids_[std::size_t(b)]->forEachInBall(
            x, [&](int j, double d2) { best = std::min(best, std::make_pair(d2, mb[std::size_t(j)])); });
        if (best.second >= 0) nearest.push_back({b, best});
      }
      for (const auto& e : nearest) {
        const std::pair<int, int> key(std::min(a, e.first), std::max(a, e.first));
        auto [it, inserted] = pair_id.emplace(key, int(pairs_.size()));
        if (inserted) pairs_.push_back({key.first, key.second});
        seeds.push_back({it->second, 0.5 * (V3(P_.col(i)) + V3(P_.col(e.second.second)))});
      }
    }
    std::vector<V3> moved(seeds.size());
    std::vector<char> ok(seeds.size(), 0);
#pragma omp parallel for schedule(dynamic, 64) num_threads(threadsFor(seeds.size() * 16))
    for (long long k = 0; k < (long long)seeds.size(); ++k) {
      const int p = seeds[std::size_t(k)].first;
      const double s = pairSpacing(p);
      V3 y = seeds[std::size_t(k)].second;
      const bool c = converge({pairs_[std::size_t(p)][0], pairs_[std::size_t(p)][1]}, y, s);
      ok[std::size_t(k)] = c && (y - seeds[std::size_t(k)].second).norm() <= meet * s;
      moved[std::size_t(k)] = y;
    }
    n_seeds_ = int(seeds.size());
    samples_.assign(pairs_.size(), {});
    std::vector<DynamicGrid> thin;
    for (std::size_t p = 0; p < pairs_.size(); ++p) thin.emplace_back(opt_.curve_spacing * pairSpacing(int(p)));
    for (std::size_t k = 0; k < seeds.size(); ++k) {
      if (!ok[k]) {
        ++n_dropped_;
        continue;
      }
      const int p = seeds[k].first;
      if (thin[std::size_t(p)].anyWithin(moved[k])) continue;
      thin[std::size_t(p)].insert(moved[k]);
      samples_[std::size_t(p)].push_back(moved[k]);
    }
  }

  // Step 3: corners where three or more labels meet.
  void findCorners() {
    const double meet = opt_.meet_distance;
    std::map<std::array<int, 3>, std::vector<V3>> candidates;
    for (std::size_t p = 0; p < pairs_.size(); ++p) {
      const int a = pairs_[p][0], b = pairs_[p][1];
      for (const V3& x : samples_[p]) {
        std::vector<int> near;
        for (int c = 0; c < labels(); ++c) {
          if (c == a || c == b) continue;
          if ((x.array() < meet_lo_[std::size_t(c)].array()).any() ||
              (x.array() > meet_hi_[std::size_t(c)].array()).any())
            continue;
          if (meet_grids_[std::size_t(c)]->anyInBall(x)) near.push_back(c);
        }
        for (int c : near) {
          std::array<int, 3> t{a, b, c};
          std::sort(t.begin(), t.end());
          candidates[t].push_back(x);
        }
      }
    }
    std::vector<Corner> found;
    for (const auto& [t, xs] : candidates) {
      const double s =
          std::max({spacing_[std::size_t(t[0])], spacing_[std::size_t(t[1])], spacing_[std::size_t(t[2])]});
      const double link = 2.0 * meet * s;
      // Single-linkage clusters (union-find).
      std::vector<int> parent(xs.size());
      std::iota(parent.begin(), parent.end(), 0);
      auto root = [&](int i) {
        while (parent[std::size_t(i)] != i) i = parent[std::size_t(i)] = parent[std::size_t(parent[std::size_t(i)])];
        return i;
      };
      for (std::size_t i = 0; i < xs.size(); ++i)
        for (std::size_t j = 0; j < i; ++j)
          if ((xs[i] - xs[j]).norm() < link) parent[std::size_t(root(int(i)))] = root(int(j));
      std::map<int, std::vector<V3>> clusters;
      for (std::size_t i = 0; i < xs.size(); ++i) clusters[root(int(i))].push_back(xs[i]);
      for (const auto& [r, members] : clusters) {
        V3 start = V3::Zero();
        for (const V3& x : members) start += x;
        start /= double(members.size());
        V3 y = start;
        if (!converge({t[0], t[1], t[2]}, y, s) || (y - start).norm() > link) continue;
        Corner c;
        c.p = y;
        c.labels = {t[0], t[1], t[2]};
        c.s = s;
        found.push_back(c);
      }
    }
    // Merge corners closer than one spacing (four or more labels), refit with all labels.
    std::vector<bool> used(found.size(), false);
    for (std::size_t i = 0; i < found.size(); ++i) {
      if (used[i]) continue;
      Corner c = found[i];
      std::vector<V3> ps{c.p};
      bool grown = true;
      used[i] = true;
      while (grown) {
        grown = false;
        for (std::size_t j = 0; j < found.size(); ++j) {
          if (used[j]) continue;
          bool close = false;
          for (const V3& q : ps) close = close || (q - found[j].p).norm() < std::max(c.s, found[j].s);
          if (!close) continue;
          used[j] = true;
          grown = true;
          ps.push_back(found[j].p);
          std::vector<int> u;
          std::set_union(c.labels.begin(), c.labels.end(), found[j].labels.begin(), found[j].labels.end(),
                         std::back_inserter(u));
          c.labels = u;
          c.s = std::max(c.s, found[j].s);
        }
      }
      if (ps.size() > 1) {
        V3 mean = V3::Zero();
        for (const V3& q : ps) mean += q;
        mean /= double(ps.size());
        V3 y = mean;
        c.p = converge(c.labels, y, c.s) && (y - mean).norm() < c.s ? y : mean;
      }
      corners_.push_back(c);
    }
  }

  bool cornerHasPair(const Corner& c, int pair) const {
    const auto& l = c.labels;
    return std::binary_search(l.begin(), l.end(), pairs_[std::size_t(pair)][0]) &&
           std::binary_search(l.begin(), l.end(), pairs_[std::size_t(pair)][1]);
  }

  // Step 4: curve pieces per pair.
  void assemblePieces() {
    for (std::size_t p = 0; p < pairs_.size(); ++p) {
      const double s = pairSpacing(int(p));
      const double r_clear = s, r_link = 3.0 * opt_.curve_spacing * s, r_bind = r_clear + r_link;
      std::vector<int> bound;
      for (std::size_t k = 0; k < corners_.size(); ++k)
        if (cornerHasPair(corners_[k], int(p))) bound.push_back(int(k));
      std::vector<V3> xs;
      for (const V3& x : samples_[p]) {
        bool near = false;
        for (int k : bound) near = near || (x - corners_[std::size_t(k)].p).norm() < r_clear;
        if (!near) xs.push_back(x);
      }
      const std::size_t m = xs.size();
      if (m == 0) {
        // Two corners of the pair with no samples between them: a curve through their midpoint.
        if (bound.size() == 2 && !samples_[p].empty()) {
          Piece pc;
          pc.pair = int(p);
          pc.start = bound[0];
          pc.end = bound[1];
          pc.samples.push_back(0.5 * (corners_[std::size_t(bound[0])].p + corners_[std::size_t(bound[1])].p));
          pieces_.push_back(pc);
        }
        continue;
      }
      auto linked = [&](std::size_t i, std::size_t j) {
        if ((xs[i] - xs[j]).norm() >= r_link) return false;
        for (int k : bound)
          if (distanceToSegment(corners_[std::size_t(k)].p, xs[i], xs[j]) < 0.75 * r_clear) return false;
        return true;
      };
      std::vector<std::vector<int>> adj(m);
      for (std::size_t i = 0; i < m; ++i)
        for (std::size_t j = 0; j < i; ++j)
          if (linked(i, j)) {
            adj[i].push_back(int(j));
            adj[j].push_back(int(i));
          }
      std::vector<int> comp(m, -1);
      for (std::size_t i0 = 0; i0 < m; ++i0) {
        if (comp[i0] >= 0) continue;
        std::vector<int> members{int(i0)};
        comp[i0] = int(i0);
        for (std::size_t q = 0; q < members.size(); ++q)
          for (int j : adj[std::size_t(members[q])])
            if (comp[std::size_t(j)] < 0) {
              comp[std::size_t(j)] = int(i0);
              members.push_back(j);
            }
        std::sort(members.begin(), members.end());
        component(int(p), xs, adj, members, bound, r_clear, r_link, r_bind);
      }
    }
  }

  /** Orders one component along the diameter path of its minimum spanning tree and splits
   *  it into pieces at the corners it passes. */
  void component(int pair, const std::vector<V3>& xs, const std::vector<std::vector<int>>& adj,
                 const std::vector<int>& members, const std::vector<int>& bound, double r_clear, double r_link,
                 double r_bind) {
    const std::size_t n = members.size();
    std::unordered_map<int, int> local;
    for (std::size_t i = 0; i < n; ++i) local[members[i]] = int(i);
    // Prim on the link graph (dense, O(n^2)).
    std::vector<double> best(n, kInf);
    std::vector<int> from(n, -1);
    std::vector<bool> in(n, false);
    std::vector<std::vector<std::pair<int, double>>> tree(n);
    best[0] = 0.0;
    for (std::size_t it = 0; it < n; ++it) {
      int u = -1;
      for (std::size_t i = 0; i < n; ++i)
        if (!in[i] && (u < 0 || best[i] < best[std::size_t(u)])) u = int(i);
      in[std::size_t(u)] = true;
      if (from[std::size_t(u)] >= 0) {
        tree[std::size_t(u)].push_back({from[std::size_t(u)], best[std::size_t(u)]});
        tree[std::size_t(from[std::size_t(u)])].push_back({u, best[std::size_t(u)]});
      }
      for (int jg : adj[std::size_t(members[std::size_t(u)])]) {
        const int j = local[jg];
        const double d = (xs[std::size_t(jg)] - xs[std::size_t(members[std::size_t(u)])]).norm();
        if (!in[std::size_t(j)] && d < best[std::size_t(j)]) {
          best[std::size_t(j)] = d;
          from[std::size_t(j)] = u;
        }
      }
    }
    auto farthest = [&](int src, std::vector<int>& prev) {
      std::vector<double> dist(n, kInf);
      prev.assign(n, -1);
      dist[std::size_t(src)] = 0.0;
      std::vector<int> stack{src};
      while (!stack.empty()) {
        const int u = stack.back();
        stack.pop_back();
        for (const auto& [v, w] : tree[std::size_t(u)])
          if (dist[std::size_t(v)] == kInf) {
            dist[std::size_t(v)] = dist[std::size_t(u)] + w;
            prev[std::size_t(v)] = u;
            stack.push_back(v);
          }
      }
      int f = src;
      for (std::size_t i = 0; i < n; ++i)
        if (dist[i] > dist[std::size_t(f)]) f = int(i);
      return f;
    };
    std::vector<int> prev;
    const int u = farthest(0, prev);
    const int v = farthest(u, prev);
    std::vector<V3> path;
    for (int w = v; w >= 0; w = prev[std::size_t(w)]) path.push_back(xs[std::size_t(members[std::size_t(w)])]);
    const std::size_t m = path.size();
    bool cyclic = m >= 4 && (path.front() - path.back()).norm() < r_link;
    for (int k : bound)
      if (cyclic && distanceToSegment(corners_[std::size_t(k)].p, path.front(), path.back()) < 0.75 * r_clear)
        cyclic = false;

    // Corners bound to this component, by split position along the path.
    std::vector<std::pair<double, int>> splits;
    V3 axis = V3::Zero();  // a one-sample path: corners before or after it along the line of the two farthest
    if (m == 1) {
      double far = -1.0;
      for (int a : bound)
        for (int b : bound) {
          const V3 d = corners_[std::size_t(b)].p - corners_[std::size_t(a)].p;
          if (d.norm() > far) {
            far = d.norm();
            axis = d;
          }
        }
    }
    for (int k : bound) {
      const V3& c = corners_[std::size_t(k)].p;
      std::size_t i = 0;
      for (std::size_t j = 1; j < m; ++j)
        if ((path[j] - c).norm() < (path[i] - c).norm()) i = j;
      if ((path[i] - c).norm() >= r_bind) continue;
      double pos;
      if (m == 1) {
        pos = (c - path[0]).dot(axis) < 0.0 ? -0.5 : 0.5;
      } else if (cyclic) {  // positions in [-0.5, m - 0.5), the loop closing between m - 1 and 0
        const std::size_t next = (i + 1) % m;
        pos = (c - path[i]).dot(path[next] - path[i]) > 0.0 ? double(i) + 0.5 : double(i) - 0.5;
        if (pos >= double(m) - 0.5) pos -= double(m);
      } else if (i + 1 < m && (c - path[i]).dot(path[i + 1] - path[i]) > 0.0) {
        pos = double(i) + 0.5;
      } else if (i > 0 && (c - path[i]).dot(path[i - 1] - path[i]) > 0.0) {
        pos = double(i) - 0.5;
      } else {
        pos = i == 0 ? -0.5 : double(i) + 0.5;  // beyond an end of the path
      }
      splits.push_back({pos, k});
    }
    // Kinks: a sample where the path turns by more than corner_angle_deg (chords to the
    // samples two steps away on either side) becomes a new 0-cell, as a turning corner of a
    // mesh chain; one per run of such samples (the sharpest), none near a bound corner.
    if (m >= 5) {
      const double cos_turn = std::cos(opt_.corner_angle_deg * kPi / 180.0);
      std::vector<double> turn(m, -kInf);  // cos of the turning angle deficit: lower = sharper
      for (std::size_t i = 0; i < m; ++i) {
        if (!cyclic && (i < 2 || i + 2 >= m)) continue;
        const V3 a = path[i] - path[(i + m - 2) % m], b = path[(i + 2) % m] - path[i];
        if (!(a.norm() > 0.0 && b.norm() > 0.0)) continue;
        bool near_corner = false;
        for (const auto& sp : splits)
          near_corner = near_corner || (path[i] - corners_[std::size_t(sp.second)].p).norm() < r_bind;
        if (!near_corner) turn[i] = -a.normalized().dot(b.normalized());  // > -cos_turn: sharper than the limit
      }
      std::vector<std::pair<double, int>> kinks;
      for (std::size_t i = 0; i < m; ++i) {
        if (!(turn[i] > -cos_turn)) continue;
        bool best = true;  // the sharpest within two steps
        for (std::size_t d = 1; d <= 2; ++d) {
          const std::size_t lo = (i + m - d) % m, hi = (i + d) % m;
          if ((cyclic || i >= d) && turn[lo] > turn[i]) best = false;
          if ((cyclic || i + d < m) && turn[hi] >= turn[i]) best = false;
        }
        if (best) kinks.push_back({double(i), addFree(path[i], pair)});
      }
      splits.insert(splits.end(), kinks.begin(), kinks.end());
    }
    std::sort(splits.begin(), splits.end());

    std::vector<Piece> out;
    if (cyclic) {
      if (splits.empty()) {
        Piece pc;
        pc.pair = pair;
        pc.samples = path;
        pc.closed = true;
        out.push_back(pc);
      } else {
        const std::size_t s0 = std::size_t(splits[0].first + 0.5);  // first index after the first split
        std::vector<V3> rot;  // the loop, starting after the first split (at -0.5)
        std::vector<double> rpos;
        for (std::size_t j = 0; j < m; ++j) rot.push_back(path[(s0 + j) % m]);
        for (auto& sp : splits) {
          double q = sp.first - double(s0);
          if (q < -0.5) q += double(m);
          rpos.push_back(q);
        }
        std::vector<std::pair<double, int>> rs;
        for (std::size_t k = 0; k < splits.size(); ++k) rs.push_back({rpos[k], splits[k].second});
        std::sort(rs.begin(), rs.end());
        rs.push_back({double(m) - 0.5, rs.front().second});  // back to the first corner
        for (std::size_t k = 0; k + 1 < rs.size(); ++k) {
          Piece pc;
          pc.pair = pair;
          pc.start = rs[k].second;
          pc.end = rs[k + 1].second;
          for (std::size_t j = 0; j < m; ++j)
            if (double(j) > rs[k].first && double(j) < rs[k + 1].first) pc.samples.push_back(rot[j]);
          out.push_back(pc);
        }
      }
    } else {
      std::vector<std::pair<double, int>> cuts;
      cuts.push_back({-kInf, -1});
      for (auto& sp : splits) cuts.push_back(sp);
      cuts.push_back({kInf, -1});
      for (std::size_t k = 0; k + 1 < cuts.size(); ++k) {
        Piece pc;
        pc.pair = pair;
        pc.start = cuts[k].second;
        pc.end = cuts[k + 1].second;
        for (std::size_t j = 0; j < m; ++j)
          if (double(j) > cuts[k].first && double(j) < cuts[k + 1].first) pc.samples.push_back(path[j]);
        if (pc.samples.empty() && (pc.start < 0 || pc.end < 0)) continue;
        if ((pc.start < 0) != (pc.end < 0)) {
          // A free end next to a corner: a spill past the corner unless it reaches beyond r_bind.
          const V3& c = corners_[std::size_t(pc.start >= 0 ? pc.start : pc.end)].p;
          double extent = 0.0;
          for (const V3& x : pc.samples) extent = std::max(extent, (x - c).norm());
          if (extent < r_bind) continue;
        }
        out.push_back(pc);
      }
    }
    for (Piece& pc : out) {
      if (pc.closed) {
        pieces_.push_back(pc);
        continue;
      }
      if (pc.start >= 0 && pc.start == pc.end) {
        // A loop through one corner: its middle sample becomes a new 0-cell.
        if (pc.samples.size() < 3) continue;
        const std::size_t mid = pc.samples.size() / 2;
        const int c = addFree(pc.samples[mid], pair);
        Piece a = pc, b = pc;
        a.end = c;
        a.samples.assign(pc.samples.begin(), pc.samples.begin() + std::ptrdiff_t(mid));
        b.start = c;
        b.samples.assign(pc.samples.begin() + std::ptrdiff_t(mid) + 1, pc.samples.end());
        pieces_.push_back(a);
        pieces_.push_back(b);
        continue;
      }
      if (pc.samples.size() < std::size_t(1 + (pc.start < 0) + (pc.end < 0))) continue;
      if (pc.start < 0) {
        pc.start = addFree(pc.samples.front(), pair);
        pc.samples.erase(pc.samples.begin());
      }
      if (pc.end < 0) {
        pc.end = addFree(pc.samples.back(), pair);
        pc.samples.pop_back();
      }
      if (pc.samples.empty())
        pc.samples.push_back(0.5 * (corners_[std::size_t(pc.start)].p + corners_[std::size_t(pc.end)].p));
      pieces_.push_back(pc);
    }
  }

  int addFree(const V3& p, int pair) {
    Corner c;
    c.p = p;
    c.s = pairSpacing(pair);
    corners_.push_back(c);
    return int(corners_.size()) - 1;
  }

  // Steps 5 and 6: the cells.
  CellComplex assemble(LabelComplexInfo* info) {
    // 0-cells: the corners some piece uses, in corner order.
    std::vector<int> point_id(corners_.size(), -1);
    int n0 = 0;
    for (const Piece& pc : pieces_)
      for (int c : {pc.start, pc.end})
        if (c >= 0) point_id[std::size_t(c)] = 0;
    for (std::size_t c = 0; c < corners_.size(); ++c)
      if (point_id[c] == 0) point_id[c] = n0++;
    const int n1 = int(pieces_.size()), L = labels();
    std::vector<Cell> cells(std::size_t(n0 + n1 + L));
    // Patches.
    std::vector<std::vector<int>> patch_curves(static_cast<std::size_t>(L));
    for (int k = 0; k < n1; ++k)
      for (int l : pairs_[std::size_t(pieces_[std::size_t(k)].pair)]) patch_curves[std::size_t(l)].push_back(n0 + k);
    std::vector<int> point_cell(std::size_t(P_.cols()), -1);
    for (int l = 0; l < L; ++l) {
      Cell& c = cells[std::size_t(n0 + n1 + l)];
      c.dim = 2;
      c.h = opt_.h_factor * spacing_[std::size_t(l)];
      c.boundary = patch_curves[std::size_t(l)];
      c.closed = c.boundary.empty();
      const std::vector<int>& m = members_[std::size_t(l)];
      std::vector<char> keep(m.size(), 1);
      const double clear = opt_.patch_clearance * spacing_[std::size_t(l)];
      if (clear > 0.0 && !c.boundary.empty()) {
        // The boundary polylines, densified to a fifth of the clearance.
        std::vector<V3> dense;
        const double step = 0.2 * clear;
        for (int id : c.boundary) {
          const Piece& pc = pieces_[std::size_t(id - n0)];
          std::vector<V3> line;
          if (pc.start >= 0) line.push_back(corners_[std::size_t(pc.start)].p);
          line.insert(line.end(), pc.samples.begin(), pc.samples.end());
          if (pc.end >= 0) line.push_back(corners_[std::size_t(pc.end)].p);
          if (pc.closed) line.push_back(pc.samples.front());
          dense.push_back(line.front());
          for (std::size_t j = 1; j < line.size(); ++j) {
            const int parts = std::max(1, int(std::ceil((line[j] - line[j - 1]).norm() / step)));
            for (int q = 1; q <= parts; ++q)
              dense.push_back(line[j - 1] + (line[j] - line[j - 1]) * (double(q) / parts));
          }
        }
        const detail::CellGrid near(dense, clear);
        std::size_t kept = 0;
        for (std::size_t i = 0; i < m.size(); ++i) {
          keep[i] = !near.anyInBall(P_.col(m[i]));
          kept += keep[i] != 0;
        }
        if (kept == 0) std::fill(keep.begin(), keep.end(), 1);
      }
      for (std::size_t i = 0; i < m.size(); ++i) {
        if (!keep[i]) continue;
        c.samples.emplace_back(V3(P_.col(m[i])), normals_[std::size_t(m[i])]);
        point_cell[std::size_t(m[i])] = n0 + n1 + l;
      }
    }
    // Curves.
    for (int k = 0; k < n1; ++k) {
      const Piece& pc = pieces_[std::size_t(k)];
      Cell& c = cells[std::size_t(n0 + k)];
      c.dim = 1;
      c.closed = pc.closed;
      c.h = opt_.h_factor * pairSpacing(pc.pair);
      for (int l : pairs_[std::size_t(pc.pair)]) c.h = std::max(c.h, cells[std::size_t(n0 + n1 + l)].h);
      for (const V3& x : pc.samples) c.samples.emplace_back(x);
      if (!pc.closed) c.boundary = {point_id[std::size_t(pc.start)], point_id[std::size_t(pc.end)]};
    }
    // Points.
    for (std::size_t q = 0; q < corners_.size(); ++q) {
      if (point_id[q] < 0) continue;
      Cell& c = cells[std::size_t(point_id[q])];
      c.dim = 0;
      c.samples.emplace_back(corners_[q].p);
      c.h = opt_.h_factor * corners_[q].s;
    }
    CellComplex cc = detail::assembleComplex(cells, n0, n1);
    if (info) {
      info->points = n0;
      info->curves = n1;
      info->patches = L;
      info->labels = values_;
      info->spacing = spacing_;
      info->patch_cell.resize(std::size_t(L));
      for (int l = 0; l < L; ++l) info->patch_cell[std::size_t(l)] = n0 + n1 + l;
      info->curve_labels.clear();
      for (const Piece& pc : pieces_)
        info->curve_labels.push_back({values_[std::size_t(pairs_[std::size_t(pc.pair)][0])],
                                      values_[std::size_t(pairs_[std::size_t(pc.pair)][1])]});
      info->point_labels.assign(std::size_t(n0), {});
      for (std::size_t q = 0; q < corners_.size(); ++q)
        if (point_id[q] >= 0)
          for (int l : corners_[q].labels)
            info->point_labels[std::size_t(point_id[q])].push_back(values_[std::size_t(l)]);
      info->point_cell = point_cell;
      info->seeds = n_seeds_;
      info->seeds_dropped = n_dropped_;
      info->relabelled = relabelled_;
    }
    return cc;
  }

  const Eigen::Ref<const Eigen::Matrix3Xd>& P_;
  const Eigen::Ref<const Eigen::Matrix3Xd>& N_;
  LabelComplexOptions opt_;
  int threads_ = 1;
  std::map<int, int> label_index_;
  std::vector<int> values_;
  std::vector<int> point_label_;
  std::vector<std::vector<int>> members_;
  std::vector<double> spacing_;
  std::vector<V3> normals_;
  std::vector<LabelSurface> surfaces_;
  std::vector<std::unique_ptr<detail::CellGrid>> meet_grids_;  // per label, radius meet_distance x s_L
  std::vector<V3> meet_lo_, meet_hi_;                          // per label: its box grown by that radius
  std::vector<std::array<int, 2>> pairs_;  // label index pairs, smaller first
  std::vector<std::vector<V3>> samples_;   // per pair: thinned curve samples
  std::vector<Corner> corners_;
  std::vector<Piece> pieces_;
  int n_seeds_ = 0, n_dropped_ = 0, relabelled_ = 0;
};

}  // namespace

CellComplex complexFromLabels(const Eigen::Ref<const Eigen::Matrix3Xd>& points, const std::vector<int>& labels,
                              const Eigen::Ref<const Eigen::Matrix3Xd>& normals, const LabelComplexOptions& options,
                              LabelComplexInfo* info) {
  Builder b(points, labels, normals, options);
  return b.build(info);
}

CellComplex complexFromLabels(const Eigen::Ref<const Eigen::Matrix3Xd>& points, const std::vector<int>& labels,
                              const LabelComplexOptions& options, LabelComplexInfo* info) {
  const Eigen::Matrix3Xd none(3, 0);
  return complexFromLabels(points, labels, none, options, info);
}

CellComplex complexFromLabels(const Eigen::Ref<const Eigen::Matrix3Xd>& points,
                              const Eigen::Ref<const Eigen::VectorXi>& labels,
                              const Eigen::Ref<const Eigen::Matrix3Xd>& normals, const LabelComplexOptions& options,
                              LabelComplexInfo* info) {
  return complexFromLabels(points, std::vector<int>(labels.data(), labels.data() + labels.size()), normals, options,
                           info);
}

}  // namespace pss
