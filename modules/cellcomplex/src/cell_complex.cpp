#include "pss/cellcomplex/cell_complex.h"

#include "cell_grid.h"
#include "pss/cellcomplex/cell_weights.h"
#include "pss/common/detail/util.h"
#include "pss/common/exceptions.h"
#include "pss/common/symmetric_eigen.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace pss {

double singularWeight(double r, double h) {
  if (!(h > 0.0) || !(r >= 0.0)) return 0.0;
  const double u = r / h;
  if (!(u < 1.0)) return 0.0;
  if (u == 0.0) return std::numeric_limits<double>::infinity();
  const double e = u - 1.0;  // in (-1, 0)
  const double l = e > -0.5 ? std::log1p(e) : std::log(u);  // log1p(u - 1) loses u below eps
  // omega = l^2 - e^2 = (l - e)(l + e); l - e = -e^2/2 + e^3/3 - e^4/4 + ... cancels near u = 1.
  double l_minus_e;
  if (e > -0.1) {
    // Series to e^12: the first omitted term is below 1e-13 / 13 relative to e^2/2.
    double term = e * e;  // e^k, k = 2
    double sum = 0.0;
    for (int k = 2; k <= 12; ++k) {
      sum += ((k % 2 == 0) ? -1.0 : 1.0) * term / double(k);
      term *= e;
    }
    l_minus_e = sum;
  } else {
    l_minus_e = l - e;
  }
  const double w = l_minus_e * (l + e);
  return w > 0.0 ? w : 0.0;
}

Eigen::Vector3d smoothBoundaryBlend(const Eigen::Vector3d& q_inf, const Eigen::Vector3d& q_j, double h_j, double h) {
  if (!(h_j < 0.0)) return q_inf;
  const double t = h_j / h;
  const double g = std::exp(-t * t);
  return g * q_inf + (1.0 - g) * q_j;
}

CellComplex::CellComplex() = default;
CellComplex::~CellComplex() = default;
CellComplex::CellComplex(const CellComplex&) = default;
CellComplex& CellComplex::operator=(const CellComplex&) = default;
CellComplex::CellComplex(CellComplex&&) noexcept = default;
CellComplex& CellComplex::operator=(CellComplex&&) noexcept = default;

int CellComplex::addCell(Cell cell) {
  cells_.push_back(std::move(cell));
  built_ = false;
  return size() - 1;
}

int CellComplex::addPoint(const Eigen::Vector3d& p, double h) {
  Cell c;
  c.dim = 0;
  c.h = h;
  c.samples.emplace_back(p);
  return addCell(std::move(c));
}

const Cell& CellComplex::cell(int id) const {
  if (id < 0 || id >= size())
    throw InvalidInputError("CellComplex::cell: id " + std::to_string(id) + " out of range [0, " +
                            std::to_string(size()) + ")");
  return cells_[std::size_t(id)];
}

void CellComplex::validate() const {
  const auto fail = [](int id, const std::string& what) {
    throw InvalidInputError("CellComplex::validate: cell " + std::to_string(id) + " " + what);
  };
  const int n = size();
  if (n == 0) throw InvalidInputError("CellComplex::validate: the complex has no cells");
  for (int id = 0; id < n; ++id) {
    const Cell& c = cells_[std::size_t(id)];
    if (c.dim < 0 || c.dim > 2) fail(id, "has dimension " + std::to_string(c.dim) + " (expected 0, 1 or 2)");
    if (!(c.h > 0.0) || !std::isfinite(c.h)) fail(id, "has support radius h = " + detail::formatNumber(c.h) + " (must be positive and finite)");
    if (c.samples.empty()) fail(id, "has no samples");
    if (c.dim == 0 && c.samples.size() != 1)
      fail(id, "is a 0-cell with " + std::to_string(c.samples.size()) + " samples (expected exactly one: its point)");
    for (std::size_t s = 0; s < c.samples.size(); ++s) {
      const CellSample& p = c.samples[s];
      if (!p.position.allFinite() || !p.normal.allFinite() || !p.tangent.allFinite())
        fail(id, "has a non-finite sample " + std::to_string(s));
    }
    if (c.closed && !c.boundary.empty()) fail(id, "is closed but lists " + std::to_string(c.boundary.size()) + " boundary cells");
    for (std::size_t k = 0; k < c.boundary.size(); ++k) {
      const int b = c.boundary[k];
      if (b < 0 || b >= n) fail(id, "has a dangling boundary reference " + std::to_string(b) + " (no such cell)");
      for (std::size_t m = 0; m < k; ++m)
        if (c.boundary[m] == b) fail(id, "lists boundary cell " + std::to_string(b) + " twice");
    }
  }
  // Cycles before dimensions: a cycle always also breaks the dimension rule, but naming the
  // cycle is the more useful message.
  std::vector<int> state(std::size_t(n), 0);  // 0 new, 1 on the stack, 2 done
  std::vector<int> path;
  std::vector<std::pair<int, std::size_t>> stack;
  for (int root = 0; root < n; ++root) {
    if (state[std::size_t(root)] != 0) continue;
    stack.push_back({root, 0});
    state[std::size_t(root)] = 1;
    path.push_back(root);
    while (!stack.empty()) {
      auto& top = stack.back();
      const Cell& c = cells_[std::size_t(top.first)];
      if (top.second < c.boundary.size()) {
        const int b = c.boundary[top.second++];
        if (state[std::size_t(b)] == 1) {
          std::string cycle;
          const auto start = std::find(path.begin(), path.end(), b);
          for (auto it = start; it != path.end(); ++it) cycle += std::to_string(*it) + " -> ";
          cycle += std::to_string(b);
          fail(b, "is in a cycle of boundary references (" + cycle + ")");
        }
        if (state[std::size_t(b)] == 0) {
          state[std::size_t(b)] = 1;
          path.push_back(b);
          stack.push_back({b, 0});
        }
      } else {
        state[std::size_t(top.first)] = 2;
        path.pop_back();
        stack.pop_back();
      }
    }
  }
  for (int id = 0; id < n; ++id) {
    const Cell& c = cells_[std::size_t(id)];
    for (int b : c.boundary) {
      const int bd = cells_[std::size_t(b)].dim;
      if (bd != c.dim - 1)
        fail(id, "(dimension " + std::to_string(c.dim) + ") is bounded by cell " + std::to_string(b) + " of dimension " +
                     std::to_string(bd) + " (expected " + std::to_string(c.dim - 1) + ")");
    }
  }
}

void CellComplex::setOptions(const CellComplexOptions& o) {
  const auto bad = [](const char* name, double v) {
    throw InvalidInputError(std::string("CellComplex::setOptions: ") + name + " = " + detail::formatNumber(v) + " out of range");
  };
  if (o.max_local_iterations < 1) bad("max_local_iterations", o.max_local_iterations);
  if (o.max_sweeps < 1) bad("max_sweeps", o.max_sweeps);
  if (!(o.local_tolerance > 0.0)) bad("local_tolerance", o.local_tolerance);
  if (!(o.sweep_tolerance > 0.0)) bad("sweep_tolerance", o.sweep_tolerance);
  if (!(o.eigen_gap >= 0.0)) bad("eigen_gap", o.eigen_gap);
  options_ = o;
}

void CellComplex::build() {
  validate();
  const int n = size();
  order_.resize(std::size_t(n));
  for (int i = 0; i < n; ++i) order_[std::size_t(i)] = i;
  std::stable_sort(order_.begin(), order_.end(),
                   [this](int a, int b) { return cells_[std::size_t(a)].dim < cells_[std::size_t(b)].dim; });
  grids_.assign(std::size_t(n), nullptr);
  has_normals_.assign(std::size_t(n), 0);
  for (int id = 0; id < n; ++id)
    for (const auto& smp : cells_[std::size_t(id)].samples)
      if (smp.normal.squaredNorm() > 0.0) has_normals_[std::size_t(id)] = 1;
  box_min_.assign(std::size_t(n), Eigen::Vector3d::Zero());
  box_max_.assign(std::size_t(n), Eigen::Vector3d::Zero());
  // Dimension order puts every boundary cell before the cells it bounds.
  for (int id : order_) {
    const Cell& c = cells_[std::size_t(id)];
    std::vector<Eigen::Vector3d> pts;
    pts.reserve(c.samples.size());
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    for (const auto& s : c.samples) {
      pts.push_back(s.position);
      lo = lo.cwiseMin(s.position);
      hi = hi.cwiseMax(s.position);
    }
    if (((hi - lo) / c.h).maxCoeff() > double(detail::CellGrid::kMax - 2))
      throw InvalidInputError("CellComplex::build: cell " + std::to_string(id) + " spans more than 2^21 support radii (h = " +
                              detail::formatNumber(c.h) + ")");
    // The cell's projections stay near its samples and its boundary's projections.
    for (int b : c.boundary) {
      lo = lo.cwiseMin(box_min_[std::size_t(b)]);
      hi = hi.cwiseMax(box_max_[std::size_t(b)]);
    }
    box_min_[std::size_t(id)] = lo.array() - c.h;
    box_max_[std::size_t(id)] = hi.array() + c.h;
    grids_[std::size_t(id)] = std::make_shared<const detail::CellGrid>(pts, c.h);
  }
  corners_.assign(std::size_t(n), {});
  for (int id = 0; id < n; ++id)
    if (cells_[std::size_t(id)].dim == 2) findCorners(id);
  built_ = true;
}

void CellComplex::findCorners(int patch) {
  // The corners of a patch: points that end exactly two of its boundary curves. At each, the
  // patch's plane (the covariance of its own samples within h), each curve's direction away
  // from the point (towards its nearest sample), and the patch's side of it: the side where the
  // patch's samples alongside that curve lie. A corner whose patch angle exceeds 180 degrees
  // (the other curve leaves on the far side) is reflex: there the patch is the union of the
  // two half-spaces, not their intersection (used by the half-space restriction, 9.4).
  const Cell& cell = cells_[std::size_t(patch)];
  std::vector<std::pair<int, int>> ends;  // (point, curve)
  for (int c : cell.boundary)
    for (int v : cells_[std::size_t(c)].boundary) ends.emplace_back(v, c);
  std::sort(ends.begin(), ends.end());
  const detail::CellGrid& grid = *grids_[std::size_t(patch)];
  for (std::size_t i = 0; i < ends.size();) {
    std::size_t j = i;
    while (j < ends.size() && ends[j].first == ends[i].first) ++j;
    if (j - i == 2 && ends[i].second != ends[i + 1].second) {
      PatchCorner pc;
      pc.point = ends[i].first;
      pc.curve[0] = ends[i].second;
      pc.curve[1] = ends[i + 1].second;
      const Eigen::Vector3d v = cells_[std::size_t(pc.point)].samples.front().position;
      std::vector<Eigen::Vector3d> near;
      grid.forEachInBall(v, [&](int k, double) { near.push_back(grid.points()[std::size_t(k)] - v); });
      bool ok = near.size() >= 3;
      Eigen::Vector3d dir[2];
      for (int a = 0; a < 2 && ok; ++a) {
        double best = std::numeric_limits<double>::infinity();
        for (const CellSample& s : cells_[std::size_t(pc.curve[a])].samples) {
          const double d2 = (s.position - v).squaredNorm();
          if (d2 < best) {
            best = d2;
            dir[a] = s.position - v;
          }
        }
        ok = dir[a].norm() > 0.0;
        if (!ok) break;
        dir[a].normalize();
        // The side: from the curve to the centroid of the samples alongside it (beyond the
        // point in the curve's direction), normal to the curve. No plane is fitted at the
        // point: on a strongly curved patch it was too rough for the side.
        Eigen::Vector3d m = Eigen::Vector3d::Zero();
        int count = 0;
        for (const auto& d : near)
          if (d.dot(dir[a]) > 0.0) m += d, ++count;
        if (count > 0) m /= double(count);
        m -= dir[a] * dir[a].dot(m);
        ok = count > 0 && m.norm() > 1e-9 * cell.h;
        if (ok) pc.side[a] = m.normalized();
      }
      if (ok) {
        // Reflex: each curve leaves on the far side of the other, and a third or more of the
        // patch's samples near the point lie outside the intersection of the two half-spaces
        // (the fandisk's notches: a half to two thirds; none at its convex corners).
        const double r0 = pc.side[0].dot(dir[1]), r1 = pc.side[1].dot(dir[0]);
        std::size_t outside = 0;
        for (const auto& d : near)
          if (pc.side[0].dot(d) < -1e-3 * cell.h || pc.side[1].dot(d) < -1e-3 * cell.h) ++outside;
        pc.reflex = r0 < 0.0 && r1 < 0.0 && 3 * outside >= near.size();
        corners_[std::size_t(patch)].push_back(pc);
      }
    }
    i = j;
  }
}

void CellComplex::cellBounds(int id, Eigen::Vector3d& lo, Eigen::Vector3d& hi) const {
  requireBuilt("cellBounds");
  if (id < 0 || id >= size())
    throw InvalidInputError("CellComplex::cellBounds: cell id " + std::to_string(id) + " out of range [0, " +
                            std::to_string(size()) + ")");
  lo = box_min_[std::size_t(id)];
  hi = box_max_[std::size_t(id)];
}

void CellComplex::requireBuilt(const char* function) const {
  if (!built_) throw InvalidInputError(std::string("CellComplex::") + function + ": the complex is not built (call build() after adding cells)");
}

}  // namespace pss
