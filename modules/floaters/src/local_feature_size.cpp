// The local feature size field of the floaters (math.md section 9): 1 / k_max at sites on the
// surface, clamped, limited in its rate of increase by Dijkstra over the sites' neighbour
// graph, and queried as the lower envelope of cones l_j + L |x - s_j|.
#include "floaters_internal.h"

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>
#include <pss/common/symmetric_eigen.h>
#include <pss/floaters/floater_resampler.h>

#include <algorithm>

#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>

#include <Eigen/Cholesky>
#include <string>

namespace pss {
namespace detail {

void PointGrid::build(const std::vector<Eigen::Vector3d>& points, double cell, int threads) {
  cell_ = cell;
  origin_ = Eigen::Vector3d::Zero();
  if (!points.empty()) {
    origin_ = points[0];
    for (const auto& p : points) origin_ = origin_.cwiseMin(p);
  }
  const long n = static_cast<long>(points.size());
  std::vector<std::pair<std::uint64_t, int>> keyed(points.size());
#pragma omp parallel for schedule(static) num_threads(threads)
  for (long i = 0; i < n; ++i) {
    const Eigen::Vector3d c = (points[i] - origin_) / cell_;
    keyed[i] = {key(static_cast<long>(std::floor(c.x())), static_cast<long>(std::floor(c.y())),
                    static_cast<long>(std::floor(c.z()))),
                static_cast<int>(i)};
  }
  std::sort(keyed.begin(), keyed.end());
  order_.resize(points.size());
  cell_keys_.clear();
  cell_start_.clear();
  for (std::size_t k = 0; k < keyed.size(); ++k) {
    order_[k] = keyed[k].second;
    if (k == 0 || keyed[k].first != keyed[k - 1].first) {
      cell_keys_.push_back(keyed[k].first);
      cell_start_.push_back(static_cast<int>(k));
    }
  }
  cell_start_.push_back(static_cast<int>(keyed.size()));
  std::size_t capacity = 16;
  while (capacity < 2 * cell_keys_.size()) capacity *= 2;
  table_.assign(capacity, 0);
  table_mask_ = capacity - 1;
  for (std::size_t c = 0; c < cell_keys_.size(); ++c) {
    std::uint64_t slot = mixBits(cell_keys_[c]) & table_mask_;
    while (table_[slot] != 0) slot = (slot + 1) & table_mask_;
    table_[slot] = static_cast<int>(c) + 1;
  }
}

bool PointGrid::range(std::uint64_t k, int& b, int& e) const {
  if (table_.empty()) return false;
  for (std::uint64_t slot = mixBits(k) & table_mask_;; slot = (slot + 1) & table_mask_) {
    const int c = table_[slot];
    if (c == 0) return false;
    if (cell_keys_[c - 1] == k) {
      b = cell_start_[c - 1];
      e = cell_start_[c];
      return true;
    }
  }
}

}  // namespace detail

namespace {

/** Median distance of a seeded subset of the samples to their nearest other sample. */
double medianSpacing(const std::vector<Eigen::Vector3d>& p, double cell, std::uint64_t seed, int threads) {
  detail::PointGrid grid;
  grid.build(p, cell, threads);
  const std::size_t m = std::min<std::size_t>(p.size(), 4000);
  std::vector<double> d(m, std::numeric_limits<double>::infinity());
  const long count = static_cast<long>(m);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (long q = 0; q < count; ++q) {
    const std::size_t i = m == p.size() ? static_cast<std::size_t>(q) : detail::mixBits(seed, 17, q) % p.size();
    double best = std::numeric_limits<double>::infinity();
    grid.forEachNear(p[i], cell, [&](int j) {
      if (static_cast<std::size_t>(j) != i) best = std::min(best, (p[j] - p[i]).squaredNorm());
    });
    d[q] = std::sqrt(best);
  }
  std::vector<double> finite;
  for (double v : d)
    if (std::isfinite(v) && v > 0.0) finite.push_back(v);
  if (finite.empty()) return cell;
  std::nth_element(finite.begin(), finite.begin() + finite.size() / 2, finite.end());
  return finite[finite.size() / 2];
}

}  // namespace

LocalFeatureSize::LocalFeatureSize(const PointSetSurface& surface, const FloaterOptions& o) : lipschitz_(o.lipschitz) {
  const std::string fn = "pss::LocalFeatureSize: ";
  if (!(o.lipschitz > 0.0 && o.lipschitz <= 1.0))
    throw InvalidInputError(fn + "lipschitz = " + detail::formatNumber(o.lipschitz) + " must be in (0, 1]");
  if (!(o.lfs_min >= 0.0) || !(o.lfs_max >= 0.0) || (o.lfs_min > 0.0 && o.lfs_max > 0.0 && o.lfs_max < o.lfs_min))
    throw InvalidInputError(fn + "lfs_min = " + detail::formatNumber(o.lfs_min) + " and lfs_max = " +
                            detail::formatNumber(o.lfs_max) + " must be >= 0 with lfs_min <= lfs_max");
  const int threads = detail::threadCount(o.threads);
  const PointSetSurface::SampleArrays a = surface.samples();
  std::vector<Eigen::Vector3d> samples(a.size);
  Eigen::AlignedBox3d box;
  for (std::size_t k = 0; k < a.size; ++k) {
    samples[k] = surface.toWorld(a.position(k));
    box.extend(samples[k]);
  }
  const double diagonal = box.diagonal().norm();
  const double spacing = medianSpacing(samples, surface.typicalRadius(), o.seed, threads);
  lfs_min_ = o.lfs_min > 0.0 ? o.lfs_min : 2.0 * spacing;
  lfs_max_ = o.lfs_max > 0.0 ? o.lfs_max : std::max(lfs_min_, 0.5 * diagonal);

  // Sites: a seeded subset of the samples (in sample order), projected; 1 / k_max there.
  std::size_t m = o.lfs_sites > 0 ? static_cast<std::size_t>(o.lfs_sites) : std::max<std::size_t>(2000, a.size / 4);
  m = std::min(m, a.size);
  std::vector<std::size_t> pick;
  if (m == a.size) {
    pick.resize(m);
    std::iota(pick.begin(), pick.end(), 0);
  } else {
    // Every sample with probability m / n, decided by a hash: the same subset for any thread count.
    const double p = static_cast<double>(m) / static_cast<double>(a.size);
    for (std::size_t k = 0; k < a.size; ++k)
      if (detail::unitRandom(o.seed, 23, k) < p) pick.push_back(k);
  }
  // Sites on the surface with their exact normals.
  std::vector<Eigen::Vector3d> site(pick.size()), site_normal(pick.size());
  std::vector<char> found(pick.size(), 0);
  ProjectionOptions po;
  po.compute_curvature = false;
  po.compute_normal = true;
  const long count = static_cast<long>(pick.size());
#pragma omp parallel num_threads(threads)
  {
    PointSetSurface::Neighborhood nb;
#pragma omp for schedule(dynamic, 64)
    for (long q = 0; q < count; ++q) {
      nb.clear();  // a fresh workspace: bit-identical results for any thread count
      const ProjectionResult r = surface.project(samples[pick[q]], po, nb);
      if (!r.ok() || !r.normal.allFinite()) continue;
      site[q] = r.point;
      site_normal[q] = r.normal;
      found[q] = 1;
    }
  }
  std::vector<Eigen::Vector3d> normals;
  for (std::size_t q = 0; q < pick.size(); ++q)
    if (found[q]) {
      sites_.push_back(site[q]);
      normals.push_back(site_normal[q]);
    }
  if (sites_.size() < 3) throw InvalidInputError(fn + "fewer than 3 samples project onto the surface");

  // Neighbour graph of the sites: all sites within reach_ (a few site spacings).
  const double site_spacing = medianSpacing(sites_, std::max(lfs_min_, 2.0 * spacing), o.seed + 1, threads);
  reach_ = 5.0 * site_spacing;
  auto grid = std::make_shared<detail::PointGrid>();
  grid->build(sites_, reach_, threads);
  const std::size_t ns = sites_.size();
  std::vector<std::vector<std::pair<int, double>>> edges(ns);
  const long nsl = static_cast<long>(ns);
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
  for (long i = 0; i < nsl; ++i)
    grid->forEachNear(sites_[i], reach_, [&](int j) {
      const double d = (sites_[j] - sites_[i]).norm();
      if (j != i && d < reach_) edges[i].push_back({j, d});
    });

  // k_max from the exact normals of the sites within reach [recon]: the least-squares shape
  // operator S (2 x 2 symmetric) with P(n_j - n_i) = S P(s_j - s_i) in the tangent plane, and
  // k_max its largest |eigenvalue|. First derivatives over ~30 sites: the exact curvature at a
  // point (second derivatives of a fit to noisy or irregular samples) scatters by tens of
  // percent, and the max of two scattered values, then the minimum of the Lipschitz limit,
  // would pull the whole field to the low end of the scatter.
  raw_.assign(ns, lfs_max_);
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
  for (long i = 0; i < nsl; ++i) {
    Eigen::Vector3d t1, t2;
    orthonormalFrame(normals[i], t1, t2);
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (const auto& e : edges[i]) {
      const Eigen::Vector3d dx = sites_[e.first] - sites_[i];
      Eigen::Vector3d dn = normals[e.first] - normals[i];
      if (normals[e.first].dot(normals[i]) < 0.0) dn = -normals[e.first] - normals[i];  // unoriented
      const double u1 = t1.dot(dx), u2 = t2.dot(dx), v1 = t1.dot(dn), v2 = t2.dot(dn);
      // v1 = a u1 + b u2, v2 = b u1 + c u2 in the unknowns (a, b, c).
      const Eigen::Vector3d r1(u1, u2, 0.0), r2(0.0, u1, u2);
      A.noalias() += r1 * r1.transpose() + r2 * r2.transpose();
      b += v1 * r1 + v2 * r2;
    }
    if (edges[i].size() < 3 || !(A.trace() > 0.0)) continue;
    const Eigen::Vector3d abc = A.ldlt().solve(b);
    if (!abc.allFinite()) continue;
    const double m = 0.5 * (abc[0] + abc[2]), h = std::sqrt(0.25 * (abc[0] - abc[2]) * (abc[0] - abc[2]) + abc[1] * abc[1]);
    const double kmax = std::max(std::abs(m + h), std::abs(m - h));
    raw_[i] = kmax > 0.0 ? std::clamp(1.0 / kmax, lfs_min_, lfs_max_) : lfs_max_;
  }
  // Dijkstra from every site at once: l_i = min(l0_i, min_j l_j + L d_ij).
  values_ = raw_;
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (std::size_t i = 0; i < ns; ++i) queue.push({values_[i], static_cast<int>(i)});
  while (!queue.empty()) {
    const Item top = queue.top();
    queue.pop();
    if (top.first > values_[top.second]) continue;
    for (const auto& e : edges[top.second]) {
      const double v = top.first + lipschitz_ * e.second;
      if (v < values_[e.first]) {
        values_[e.first] = v;
        queue.push({v, e.first});
      }
    }
  }
  grid_ = grid;
}

double LocalFeatureSize::at(const Eigen::Vector3d& x) const {
  double best = std::numeric_limits<double>::infinity();
  for (double r = reach_; !std::isfinite(best) && r <= 64.0 * reach_; r *= 4.0)
    grid_->forEachNear(x, r, [&](int j) { best = std::min(best, values_[j] + lipschitz_ * (x - sites_[j]).norm()); });
  return std::isfinite(best) ? std::clamp(best, lfs_min_, lfs_max_) : lfs_max_;
}

}  // namespace pss
