// Adaptive image/object-space sampling for display (seed ch. 10; math.md "Adaptive sampling
// for display"). The seed names the pieces (query quads from 16 x 16 pixels, valid quads,
// the quad queue, the test map, temporary quads); the thresholds and the handling of partly
// covered quads are [recon] (DisplayOptions).
#include <pss/display/adaptive_display.h>

#include <pss/common/detail/util.h>
#include <pss/common/exceptions.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

namespace pss {
namespace {

/** A query quad: the pixel centres x0..x1, y0..y1 (x1 > x0, y1 > y0). */
struct Query {
  int x0, y0, x1, y1;
  bool terminal() const { return x1 - x0 <= 1 && y1 - y0 <= 1; }
  int xm() const { return (x0 + x1) / 2; }
  int ym() const { return (y0 + y1) / 2; }
};

enum class Outcome : std::uint8_t { Valid, Empty, Split, Pixels };

/** The rays of one view on the pixel lattice: each pixel's ray is cast at most once. */
class FrameRays {
public:
  /** \a reach: per pixel, whether its ray can meet the surface at all (null: every pixel);
   *  a ray outside it is a known miss, answered without casting. */
  FrameRays(int width, int height, const std::vector<std::uint8_t>* reach)
      : width_(width), index_(static_cast<std::size_t>(width) * height, -1), reach_(reach) {
    miss_.status = PointStatus::OutOfDomain;
  }
  /** True when the ray was not cast or requested before and must be cast. */
  bool request(int x, int y) {
    const std::size_t k = static_cast<std::size_t>(y) * width_ + x;
    if (index_[k] != -1) return false;
    if (reach_ && !(*reach_)[k]) {
      index_[k] = kKnownMiss;
      return false;
    }
    index_[k] = -2;
    pending_.push_back(k);
    return true;
  }
  std::size_t lone = 0;  ///< rays requested for lone pixels
  /** Casts the pending rays as one batch (RayIntersection's parallel call: thread-count independent). */
  void cast(const PinholeCamera& camera, const RayIntersection& caster) {
    if (pending_.empty()) return;
    std::vector<Ray> batch(pending_.size());
    for (std::size_t i = 0; i < pending_.size(); ++i)
      batch[i] = camera.ray(static_cast<int>(pending_[i] % width_), static_cast<int>(pending_[i] / width_));
    std::vector<RayHit> hits;
    caster.intersect(batch, hits);
    for (std::size_t i = 0; i < pending_.size(); ++i) {
      index_[pending_[i]] = static_cast<std::int32_t>(rays_.size());
      DisplayRay r;
      r.x = static_cast<int>(pending_[i] % width_);
      r.y = static_cast<int>(pending_[i] / width_);
      r.hit = hits[i];
      rays_.push_back(r);
    }
    pending_.clear();
  }
  const RayHit& at(int x, int y) const {
    const std::int32_t i = index_[static_cast<std::size_t>(y) * width_ + x];
    return i == kKnownMiss ? miss_ : rays_[i].hit;
  }
  /** The ray of pixel \a k in rays() (>= 0), or negative: not cast. */
  std::int32_t index(std::size_t k) const { return index_[k]; }
  std::vector<DisplayRay>& rays() { return rays_; }

private:
  static constexpr std::int32_t kKnownMiss = -3;
  int width_;
  std::vector<std::int32_t> index_;
  const std::vector<std::uint8_t>* reach_;
  RayHit miss_;  // a known miss: no hit, no volume passed (segments = 0)
  std::vector<std::size_t> pending_;
  std::vector<DisplayRay> rays_;
};

/** Object-space size of one pixel at \a depth. */
double pixelFootprint(const PinholeCamera& camera, double depth) {
  if (camera.fx > 0) return depth / std::max(camera.fx, camera.fy);
  return depth * 2.0 * camera.tan_half_fov / camera.height;
}

/** Counts of uncovered pixels over rectangles (a summed-area table). */
class UncoveredCount {
public:
  UncoveredCount(const std::vector<std::uint8_t>& covered, int width, int height)
      : w_(width + 1), sum_(static_cast<std::size_t>(width + 1) * (height + 1), 0) {
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x)
        sum_[at(x + 1, y + 1)] = sum_[at(x, y + 1)] + sum_[at(x + 1, y)] - sum_[at(x, y)] +
                                 (covered[static_cast<std::size_t>(y) * width + x] ? 0 : 1);
  }
  /** Uncovered pixels with x0 <= x <= x1, y0 <= y <= y1. */
  std::int64_t count(const Query& q) const {
    return sum_[at(q.x1 + 1, q.y1 + 1)] - sum_[at(q.x0, q.y1 + 1)] - sum_[at(q.x1 + 1, q.y0)] + sum_[at(q.x0, q.y0)];
  }

private:
  std::size_t at(int x, int y) const { return static_cast<std::size_t>(y) * w_ + x; }
  int w_;
  std::vector<std::int64_t> sum_;
};

/** The pixels whose rays can meet the surface: the union of the screen rectangles of the
 *  samples' supports (the cube about each support ball, radius h_k, the largest half-axis
 *  of an ellipsoid), widened by a pixel. The surface is defined only inside a support, so a
 *  ray outside them all misses. A cube reaching to or behind the eye's plane covers the image. */
std::vector<std::uint8_t> reachMask(const PointSetSurface& surface, const PinholeCamera& camera) {
  const int w = camera.width, h = camera.height;
  std::vector<std::uint8_t> mask(static_cast<std::size_t>(w) * h, 0);
  std::vector<std::int32_t> runs(static_cast<std::size_t>(w + 1) * h, 0);  // per row: +1 at a start, -1 past an end
  const PointSetSurface::SampleArrays sa = surface.samples();
  const Eigen::Vector3d origin = surface.origin();
  for (std::size_t i = 0; i < surface.size(); ++i) {
    const Eigen::Vector3d c = origin + sa.position(i);
    const double r = sa.radius[i];
    double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
    int behind = 0;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d p = c + Eigen::Vector3d(k & 1 ? r : -r, k & 2 ? r : -r, k & 4 ? r : -r);
      Eigen::Vector2d px;
      double depth = 0;
      if (!projectPoint(camera, p, px, depth)) {
        ++behind;
        continue;
      }
      x0 = std::min(x0, px.x()), x1 = std::max(x1, px.x()), y0 = std::min(y0, px.y()), y1 = std::max(y1, px.y());
    }
    if (behind == 8) continue;  // wholly behind the eye: no ray of the view meets it
    if (behind > 0) {           // reaching to the eye's plane: it may be anywhere on the image
      std::fill(mask.begin(), mask.end(), std::uint8_t(1));
      return mask;
    }
    if (x1 < -1.0 || y1 < -1.0 || x0 > w || y0 > h) continue;  // off the image
    const int ix0 = std::max(0, int(std::floor(x0)) - 1), ix1 = std::min(w - 1, int(std::ceil(x1)) + 1);
    const int iy0 = std::max(0, int(std::floor(y0)) - 1), iy1 = std::min(h - 1, int(std::ceil(y1)) + 1);
    for (int y = iy0; y <= iy1; ++y) {
      ++runs[static_cast<std::size_t>(y) * (w + 1) + ix0];
      --runs[static_cast<std::size_t>(y) * (w + 1) + ix1 + 1];
    }
  }
  for (int y = 0; y < h; ++y) {
    std::int32_t open = 0;
    for (int x = 0; x < w; ++x) {
      open += runs[static_cast<std::size_t>(y) * (w + 1) + x];
      mask[static_cast<std::size_t>(y) * w + x] = open > 0;
    }
  }
  return mask;
}

/** The children of \a q: halves along each side longer than one pixel. */
void split(const Query& q, std::vector<Query>& out) {
  const int xs[3] = {q.x0, q.xm(), q.x1}, ys[3] = {q.y0, q.ym(), q.y1};
  const int nx = q.x1 - q.x0 >= 2 ? 2 : 1, ny = q.y1 - q.y0 >= 2 ? 2 : 1;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const Query c = nx == 2 ? Query{xs[i], 0, xs[i + 1], 0} : Query{q.x0, 0, q.x1, 0};
      const Query r = ny == 2 ? Query{c.x0, ys[j], c.x1, ys[j + 1]} : Query{c.x0, q.y0, c.x1, q.y1};
      out.push_back(r);
    }
}

/** Sorts quads by the test map: a quad with no uncovered pixel is done; one with at least
 *  query_fraction of its pixels uncovered (a one-pixel quad: whole_pixels) is a query quad; a
 *  partly covered one-pixel quad casts its uncovered pixels alone; the others split on the
 *  coverage alone (no rays). */
void classify(const Query& q, const UncoveredCount& uncovered, const std::vector<std::uint8_t>& covered, int width,
              const DisplayOptions& o, std::vector<Query>& queries, FrameRays& rays, const UncoveredCount* outside) {
  const std::int64_t u = uncovered.count(q), n = std::int64_t(q.x1 - q.x0 + 1) * (q.y1 - q.y0 + 1);
  if (u == 0) return;
  if (outside && outside->count(q) == n) return;  // no ray of it can meet the surface: background
  if (u == n || double(u) >= o.query_fraction * double(n) || (q.terminal() && u >= o.whole_pixels)) {
    queries.push_back(q);
    return;
  }
  if (q.terminal()) {
    for (int y = q.y0; y <= q.y1; ++y)
      for (int x = q.x0; x <= q.x1; ++x)
        if (!covered[static_cast<std::size_t>(y) * width + x]) rays.lone += rays.request(x, y);
    return;
  }
  std::vector<Query> children;
  split(q, children);
  for (const Query& c : children) classify(c, uncovered, covered, width, o, queries, rays, outside);
}

}  // namespace

AdaptiveDisplaySampler::AdaptiveDisplaySampler(const RayIntersection& caster, const DisplayOptions& options)
    : caster_(caster), options_(options) {
  const std::string fn = "AdaptiveDisplaySampler: ";
  const DisplayOptions& o = options_;
  if (o.root_size < 1) throw InvalidInputError(fn + "root_size = " + std::to_string(o.root_size) + " must be >= 1");
  if (!(o.normal_angle > 0 && o.normal_angle < 180)) throw InvalidInputError(fn + "normal_angle must be in (0, 180)");
  if (!(o.centre_normal_angle > 0 && o.centre_normal_angle < 180))
    throw InvalidInputError(fn + "centre_normal_angle must be in (0, 180)");
  if (!(o.jump_angle > 0 && o.jump_angle <= 90)) throw InvalidInputError(fn + "jump_angle must be in (0, 90]");
  if (!(o.epsilon >= 0) || !std::isfinite(o.epsilon)) throw InvalidInputError(fn + "epsilon must be >= 0");
  if (!(o.epsilon_pixels > 0) || !std::isfinite(o.epsilon_pixels))
    throw InvalidInputError(fn + "epsilon_pixels must be positive");
  if (o.max_queue < 1) throw InvalidInputError(fn + "max_queue must be >= 1");
  if (o.gap_size < 0) throw InvalidInputError(fn + "gap_size must be >= 0");
  if (!(o.query_fraction > 0 && o.query_fraction <= 1)) throw InvalidInputError(fn + "query_fraction must be in (0, 1]");
  if (o.probe_spacing < 0) throw InvalidInputError(fn + "probe_spacing must be >= 0");
  if (!(o.max_stretch >= 1)) throw InvalidInputError(fn + "max_stretch must be >= 1");
  if (o.near_miss_size < 0) throw InvalidInputError(fn + "near_miss_size must be >= 0");
  if (!(o.boundary_off_center > 0)) throw InvalidInputError(fn + "boundary_off_center must be positive");
  if (o.boundary_size < 1) throw InvalidInputError(fn + "boundary_size must be >= 1");
  if (o.whole_pixels < 1) throw InvalidInputError(fn + "whole_pixels must be >= 1");
  if (!(o.gap_depth >= 0)) throw InvalidInputError(fn + "gap_depth must be >= 0");
  if (!(o.ambient >= 0 && o.ambient <= 1)) throw InvalidInputError(fn + "ambient must be in [0, 1]");
}

namespace {

/** The smoothness tests of a quad with all four corners hit: corner normals pairwise within
 *  normal_angle, and no edge or diagonal leaving a corner's tangent plane by more than
 *  jump_angle (a depth jump). */
bool smoothQuad(const DisplayQuad& q, const DisplayOptions& o) {
  const double cos_n = std::cos(o.normal_angle * M_PI / 180.0), sin_j = std::sin(o.jump_angle * M_PI / 180.0);
  for (int a = 0; a < 4; ++a)
    for (int b = a + 1; b < 4; ++b) {
      if (q.normal[a].dot(q.normal[b]) < cos_n) return false;
      const Eigen::Vector3d e = q.corner[b] - q.corner[a];
      const double len = e.norm();
      if (std::abs(q.normal[a].dot(e)) > sin_j * len || std::abs(q.normal[b].dot(e)) > sin_j * len) return false;
    }
  return true;
}

/** The normal of \a h turned towards the ray's origin (direction \a d). */
Eigen::Vector3d facing(const RayHit& h, const Eigen::Vector3d& d) {
  return h.normal.dot(d) > 0 ? Eigen::Vector3d(-h.normal) : h.normal;
}

/** One query quad whose rays are cast: Valid (with \a out), Empty, Split or Pixels (a
 *  one-pixel quad that is not valid: its four pixels keep their own rays). \a limit: the
 *  off-center value of a hit near the surface's boundary. */
Outcome evaluate(const Query& q, const FrameRays& rays, const PinholeCamera& camera, const DisplayOptions& o,
                 double limit, DisplayQuad& out) {
  const int xs[4] = {q.x0, q.x1, q.x1, q.x0}, ys[4] = {q.y0, q.y0, q.y1, q.y1};
  int hits = 0;
  for (int k = 0; k < 4; ++k) hits += rays.at(xs[k], ys[k]).hit();
  const bool terminal = q.terminal();
  const RayHit* centre = terminal ? nullptr : &rays.at(q.xm(), q.ym());
  if (hits == 0 && (terminal || !centre->hit())) {
    // All rays missed. When one of them passed a sample's bounding volume, the surface may be
    // near: split down to near_miss_size, so that thin pieces between the rays are not lost.
    const int side = std::max(q.x1 - q.x0, q.y1 - q.y0);
    if (terminal || side <= o.near_miss_size) return Outcome::Empty;
    bool near = centre->segments > 0;
    for (int k = 0; k < 4; ++k) near = near || rays.at(xs[k], ys[k]).segments > 0;
    return near ? Outcome::Split : Outcome::Empty;
  }
  const Outcome fail = terminal ? Outcome::Pixels : Outcome::Split;
  if (hits < 4) return fail;
  for (int k = 0; k < 4; ++k) {
    const RayHit& h = rays.at(xs[k], ys[k]);
    out.corner[k] = h.point;
    out.normal[k] = facing(h, h.point - camera.eye);
  }
  if (!smoothQuad(out, o)) return fail;
  if (std::max(q.x1 - q.x0, q.y1 - q.y0) > o.boundary_size) {  // near the surface's boundary: small quads only
    bool boundary = !terminal && centre->hit() && centre->off_center > limit;
    for (int k = 0; k < 4; ++k) boundary = boundary || rays.at(xs[k], ys[k]).off_center > limit;
    if (boundary) return Outcome::Split;
  }
  if (!terminal) {
    if (!centre->hit()) return Outcome::Split;
    const double u = double(q.xm() - q.x0) / (q.x1 - q.x0), v = double(q.ym() - q.y0) / (q.y1 - q.y0);
    const double w[4] = {(1 - u) * (1 - v), u * (1 - v), u * v, (1 - u) * v};
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
    for (int k = 0; k < 4; ++k) p += w[k] * out.corner[k], n += w[k] * out.normal[k];
    const double depth = (centre->point - camera.eye).dot(camera.forward);
    const double eps = o.epsilon > 0 ? o.epsilon : o.epsilon_pixels * pixelFootprint(camera, depth);
    // The drawn triangles meet along the diagonal 0-2: its midpoint leaves the bilinear centre by the twist.
    const double twist = 0.25 * (out.corner[0] + out.corner[2] - out.corner[1] - out.corner[3]).norm();
    if ((centre->point - p).norm() > eps || twist > eps) return Outcome::Split;
    const Eigen::Vector3d nc = facing(*centre, centre->point - camera.eye);
    if (!(n.norm() > 0) || nc.dot(n.normalized()) < std::cos(o.centre_normal_angle * M_PI / 180.0))
      return Outcome::Split;
  }
  out.x0 = q.x0, out.y0 = q.y0, out.x1 = q.x1, out.y1 = q.y1;
  return Outcome::Valid;
}

/** True when \a q covers more than \a limit times the image area it had in the view that made
 *  it (seen more frontally now: its sampling is too coarse for this view). */
bool stretched(const DisplayQuad& q, const PinholeCamera& camera, double limit) {
  Eigen::Vector2d p[4];
  for (int k = 0; k < 4; ++k) {
    double depth = 0;
    if (!projectPoint(camera, q.corner[k], p[k], depth)) return false;  // the rasteriser skips it anyway
  }
  double area = 0;
  for (int k = 0; k < 4; ++k) area += p[k].x() * p[(k + 1) % 4].y() - p[(k + 1) % 4].x() * p[k].y();
  return 0.5 * std::abs(area) > limit * double(q.x1 - q.x0) * double(q.y1 - q.y0);
}

/** Temporary quads: an uncovered pixel between two covered pixels of similar depth at most
 *  gap_size apart in its row (else its column) takes their linear interpolation. Reads only
 *  the quads' coverage, so every pixel is independent. */
void fillGaps(const TestMap& map, const DisplayOptions& o, std::vector<std::uint8_t>& temp, std::vector<float>& depth,
              std::vector<Eigen::Vector3f>& normal, int threads) {
  const int w = map.width, h = map.height, g = o.gap_size;
  temp.assign(map.quad.size(), 0);
  depth.assign(map.quad.size(), std::numeric_limits<float>::infinity());
  normal.assign(map.quad.size(), Eigen::Vector3f::Zero());
  if (g <= 0) return;
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t k = static_cast<std::size_t>(y) * w + x;
      if (map.quad[k] >= 0) continue;
      for (int axis = 0; axis < 2 && !temp[k]; ++axis) {
        const int dx = axis == 0 ? 1 : 0, dy = 1 - dx;
        int lo = 1, hi = 1;
        auto inside = [&](int s) { return x + s * dx >= 0 && x + s * dx < w && y + s * dy >= 0 && y + s * dy < h; };
        auto cov = [&](int s) { return map.quad[static_cast<std::size_t>(y + s * dy) * w + x + s * dx] >= 0; };
        while (lo <= g && inside(-lo) && !cov(-lo)) ++lo;
        while (hi <= g && inside(hi) && !cov(hi)) ++hi;
        if (lo + hi - 1 > g || !inside(-lo) || !inside(hi) || !cov(-lo) || !cov(hi)) continue;
        const std::size_t a = static_cast<std::size_t>(y - lo * dy) * w + x - lo * dx;
        const std::size_t b = static_cast<std::size_t>(y + hi * dy) * w + x + hi * dx;
        if (std::abs(map.depth[a] - map.depth[b]) > o.gap_depth * std::min(map.depth[a], map.depth[b])) continue;
        const float t = float(lo) / float(lo + hi);
        const Eigen::Vector3f n = (1 - t) * map.normal[a] + t * map.normal[b];
        if (!(n.norm() > 0)) continue;
        temp[k] = 1;
        depth[k] = (1 - t) * map.depth[a] + t * map.depth[b];
        normal[k] = n.normalized();
      }
    }
}

/** The seed's remedy for new occluders: one ray at the centre of every probe_spacing cell
 *  whose centre the old quads cover; where it hits nearer than the test map by more than
 *  gap_depth of the depth, or misses, the cell is cleared (its quads and temporary quads) and
 *  sampled again in this view. */
void probeOccluders(const PinholeCamera& camera, const DisplayOptions& o, const RayIntersection& caster,
                    FrameRays& rays, TestMap& map, std::vector<std::uint8_t>& temp) {
  const int w = map.width, h = map.height, s = o.probe_spacing;
  std::vector<std::pair<int, int>> probes;
  for (int y0 = 0; y0 < h; y0 += s)
    for (int x0 = 0; x0 < w; x0 += s) {
      const int x = std::min(x0 + s / 2, w - 1), y = std::min(y0 + s / 2, h - 1);
      if (map.quad[static_cast<std::size_t>(y) * w + x] < 0) continue;
      probes.emplace_back(x, y);
      rays.request(x, y);
    }
  rays.cast(camera, caster);
  for (const auto& p : probes) {
    const RayHit& hit = rays.at(p.first, p.second);
    const double old = map.depth[static_cast<std::size_t>(p.second) * w + p.first];
    const double now = hit.hit() ? (hit.point - camera.eye).dot(camera.forward) : std::numeric_limits<double>::infinity();
    if (hit.hit() && now >= old * (1.0 - o.gap_depth)) continue;
    const int x0 = p.first / s * s, y0 = p.second / s * s;
    for (int y = y0; y < std::min(h, y0 + s); ++y)
      for (int x = x0; x < std::min(w, x0 + s); ++x) {
        const std::size_t k = static_cast<std::size_t>(y) * w + x;
        map.quad[k] = -1;
        map.depth[k] = std::numeric_limits<float>::infinity();
        temp[k] = 0;
      }
  }
}

}  // namespace

DisplayFrame AdaptiveDisplaySampler::render(const PinholeCamera& camera) {
  const int w = camera.width, h = camera.height;
  if (w < 2 || h < 2)
    throw InvalidInputError("AdaptiveDisplaySampler::render: the image is " + std::to_string(w) + " x " +
                            std::to_string(h) + "; it needs at least 2 x 2 pixels");
  const int threads = detail::threadCount(options_.threads);
  DisplayFrame frame;
  frame.width = w, frame.height = h;
  const std::size_t pixels = static_cast<std::size_t>(w) * h;

  // 1. The queue into the test map, culled by the stricter rule and by winding.
  TestMap map(w, h);
  std::vector<char> stale(queue_.size(), 0);
  for (std::size_t i = 0; i < queue_.size(); ++i) {
    const DisplayQuad& q = queue_[i];
    if (facesAway(q, camera.eye)) continue;
    if (stretched(q, camera, options_.max_stretch)) {
      stale[i] = 1;
      continue;
    }
    if (rasterizeQuad(q, camera, static_cast<std::int32_t>(frame.quads.size()), map) > 0) frame.quads.push_back(q);
  }
  frame.reused_quads = frame.quads.size();
  std::size_t kept = 0;  // a stretched quad leaves the queue: its region is sampled again in this view
  for (std::size_t i = 0; i < queue_.size(); ++i)
    if (!stale[i]) queue_[kept++] = queue_[i];
  frame.stale_quads = queue_.size() - kept;
  queue_.resize(kept);

  // 2. Temporary quads over small gaps; 3. query quads over what stays uncovered.
  std::vector<std::uint8_t> temp, covered(pixels);
  std::vector<float> temp_depth;
  std::vector<Eigen::Vector3f> temp_normal;
  fillGaps(map, options_, temp, temp_depth, temp_normal, threads);
  std::vector<std::uint8_t> reach;
  if (options_.cull_by_bounds) reach = reachMask(caster_.surface(), camera);
  const bool cull = options_.cull_by_bounds;
  FrameRays rays(w, h, cull ? &reach : nullptr);
  std::unique_ptr<UncoveredCount> outside;  // counts of the pixels outside the reach
  if (cull) outside = std::make_unique<UncoveredCount>(reach, w, h);
  if (options_.probe_spacing > 0) probeOccluders(camera, options_, caster_, rays, map, temp);
  for (std::size_t k = 0; k < pixels; ++k) covered[k] = map.quad[k] >= 0 || temp[k];
  const UncoveredCount uncovered(covered, w, h);
  std::vector<Query> level;
  const int r = options_.root_size;
  for (int y0 = 0; y0 < h - 1; y0 += r)
    for (int x0 = 0; x0 < w - 1; x0 += r)
      classify(Query{x0, y0, std::min(x0 + r, w - 1), std::min(y0 + r, h - 1)}, uncovered, covered, w, options_, level,
               rays, outside.get());

  // The off-center value above which a hit counts as near the boundary (none without the limit).
  const SurfaceOptions& so = caster_.surface().options();
  const double boundary = so.off_center_limit ? options_.boundary_off_center * (1.0 - so.off_center_epsilon)
                                              : std::numeric_limits<double>::infinity();
  // Level by level: one batch of rays, then every quad of the level on its own (in parallel).
  std::vector<DisplayQuad> made;
  while (!level.empty()) {
    for (const Query& q : level) {
      rays.request(q.x0, q.y0), rays.request(q.x1, q.y0), rays.request(q.x1, q.y1), rays.request(q.x0, q.y1);
      if (!q.terminal()) rays.request(q.xm(), q.ym());
    }
    rays.cast(camera, caster_);
    std::vector<Outcome> outcome(level.size());
    std::vector<DisplayQuad> quad(level.size());
#pragma omp parallel for schedule(dynamic, 64) num_threads(threads)
    for (std::int64_t i = 0; i < static_cast<std::int64_t>(level.size()); ++i) {
      outcome[i] = evaluate(level[i], rays, camera, options_, boundary, quad[i]);
      quad[i].frame = frame_;
    }
    frame.query_quads += level.size();
    std::vector<Query> next, children;
    for (std::size_t i = 0; i < level.size(); ++i) {
      if (outcome[i] == Outcome::Valid) made.push_back(quad[i]);
      if (outcome[i] != Outcome::Split) continue;
      children.clear();
      split(level[i], children);  // the children of a partly covered quad are sorted by the test map again
      for (const Query& c : children) classify(c, uncovered, covered, w, options_, next, rays, outside.get());
    }
    level.swap(next);
  }
  rays.cast(camera, caster_);  // the lone pixels of partly covered one-pixel quads, when no level followed
  for (const DisplayQuad& q : made) {
    rasterizeQuad(q, camera, static_cast<std::int32_t>(frame.quads.size()), map);
    frame.quads.push_back(q);
  }
  frame.new_quads = made.size();

  // 4. The image: a pixel's own ray first, then the quads, then the temporary quads.
  frame.light.assign(pixels, std::numeric_limits<float>::quiet_NaN());
  frame.depth.assign(pixels, std::numeric_limits<float>::infinity());
  frame.source.assign(pixels, PixelSource::Background);
  const double amb = options_.ambient;
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t k = static_cast<std::size_t>(y) * w + x;
      if (cull && !reach[k]) continue;  // no surface there: a quad reaching here overshoots
      const Eigen::Vector3d d = camera.ray(x, y).direction;
      Eigen::Vector3d n;
      if (rays.index(k) >= 0) {
        const RayHit& hit = rays.rays()[rays.index(k)].hit;
        if (!hit.hit()) continue;
        frame.source[k] = PixelSource::Ray;
        frame.depth[k] = static_cast<float>((hit.point - camera.eye).dot(camera.forward));
        n = hit.normal;
      } else if (map.quad[k] >= 0) {
        frame.source[k] = PixelSource::Quad;
        frame.depth[k] = map.depth[k];
        n = map.normal[k].cast<double>();
      } else if (temp[k]) {
        frame.source[k] = PixelSource::Temporary;
        frame.depth[k] = temp_depth[k];
        n = temp_normal[k].cast<double>();
      } else {
        continue;
      }
      frame.light[k] = static_cast<float>(amb + (1.0 - amb) * std::abs(n.dot(d)));
    }
  for (std::size_t k = 0; k < pixels; ++k) frame.temporary_pixels += frame.source[k] == PixelSource::Temporary;
  frame.lone_rays = rays.lone;
  frame.rays = std::move(rays.rays());

  for (const DisplayQuad& q : made) queue_.push_back(q);
  while (queue_.size() > options_.max_queue) queue_.pop_front();
  ++frame_;
  return frame;
}

double psnr(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
  if (a.size() != b.size() || a.empty())
    throw InvalidInputError("psnr: the images have " + std::to_string(a.size()) + " and " + std::to_string(b.size()) +
                            " bytes; they need the same non-zero size");
  double se = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = double(a[i]) - double(b[i]);
    se += d * d;
  }
  if (se == 0.0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(255.0 * 255.0 * double(a.size()) / se);
}

std::vector<std::uint8_t> shadeRgb(const std::vector<float>& light, const double base[3],
                                   const unsigned char background[3]) {
  std::vector<std::uint8_t> rgb(3 * light.size());
  for (std::size_t k = 0; k < light.size(); ++k)
    for (int c = 0; c < 3; ++c) {
      const double v = std::isnan(light[k]) ? background[c]
                                            : std::clamp(255.0 * base[c] * std::clamp(double(light[k]), 0.0, 1.0), 0.0, 255.0);
      rgb[3 * k + c] = static_cast<std::uint8_t>(std::lround(v));
    }
  return rgb;
}

}  // namespace pss
