// RayTracer and SampleFieldInterpolator (ray_tracing.h).
#include <pss/surface/ray_tracing.h>

#include <pss/common/exceptions.h>
#include <pss/common/weight_kernels.h>

#include <cmath>
#include <limits>
#include <string>

namespace pss {

namespace {

// An orthonormal frame (t1, t2, n) about the unit vector n without a branch on its direction
// (the construction of Duff et al. 2017, "Building an orthonormal basis, revisited").
void frameAbout(const Eigen::Vector3d& n, Eigen::Vector3d& t1, Eigen::Vector3d& t2) {
  const double sign = std::copysign(1.0, n.z());
  const double a = -1.0 / (sign + n.z());
  const double b = n.x() * n.y() * a;
  t1 = Eigen::Vector3d(1.0 + sign * n.x() * n.x() * a, sign * b, -sign * n.x());
  t2 = Eigen::Vector3d(b, sign + n.y() * n.y() * a, -n.y());
}

}  // namespace

RayTracer::RayTracer(const RayIntersection& caster, const RayTracingOptions& options)
    : caster_(caster), options_(options) {
  const std::string fn = "pss::RayTracer: ";
  if (options_.occlusion_rays < 0) throw InvalidInputError(fn + "occlusion_rays must be >= 0");
  if (!(options_.occlusion_distance > 0)) throw InvalidInputError(fn + "occlusion_distance must be > 0");
  if (!(options_.offset >= 0)) throw InvalidInputError(fn + "offset must be >= 0");
  if (!(options_.ambient >= 0 && options_.ambient <= 1)) throw InvalidInputError(fn + "ambient must be in [0, 1]");
  if (options_.lights.size() > 32) throw InvalidInputError(fn + "at most 32 lights");
  for (DirectionalLight& l : options_.lights) {
    if (!(l.direction.norm() > 0) || !l.direction.allFinite())
      throw InvalidInputError(fn + "a light direction is zero or not finite");
    if (!(l.intensity >= 0)) throw InvalidInputError(fn + "a light intensity is negative");
    l.direction.normalize();
  }
  // Cosine-weighted Fibonacci spiral over the hemisphere about +z: equal-area rings
  // (u = (k + 1/2) / K), golden-angle turns.
  const int K = options_.occlusion_rays;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  pattern_.resize(K);
  for (int k = 0; k < K; ++k) {
    const double u = (k + 0.5) / K, r = std::sqrt(u), phi = golden * k;
    pattern_[k] = Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), std::sqrt(1.0 - u));
  }
}

void RayTracer::trace(const std::vector<Ray>& rays, std::vector<RayHit>& hits, std::vector<TracedShade>& shades) const {
  caster_.intersect(rays, hits);
  const std::size_t n = rays.size();
  shades.assign(n, TracedShade());
  const double h = caster_.surface().typicalRadius();
  const double lift = options_.offset * h, reach = options_.occlusion_distance * h;
  const std::size_t L = options_.lights.size(), K = pattern_.size();
  const bool cast_shadows = options_.shadows && L > 0;

  // Seen-side normals, and the secondary rays of every hit in a fixed order: its shadow rays
  // (lights facing it), then its occlusion rays.
  std::vector<Eigen::Vector3d> seen(n);
  std::vector<Ray> secondary;
  std::vector<std::size_t> first(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    first[i] = secondary.size();
    if (!hits[i].hit()) continue;
    const Eigen::Vector3d d = rays[i].direction.normalized();
    Eigen::Vector3d nc = hits[i].normal;
    if (nc.dot(d) > 0) nc = -nc;
    seen[i] = nc;
    const Eigen::Vector3d origin = hits[i].point + lift * nc;
    if (cast_shadows)
      for (std::size_t l = 0; l < L; ++l)
        if (nc.dot(options_.lights[l].direction) > 0) secondary.push_back(Ray{origin, options_.lights[l].direction});
    if (K > 0) {
      Eigen::Vector3d t1, t2;
      frameAbout(nc, t1, t2);
      for (const Eigen::Vector3d& p : pattern_) secondary.push_back(Ray{origin, p.x() * t1 + p.y() * t2 + p.z() * nc});
    }
  }
  first[n] = secondary.size();
  std::vector<RayHit> blocked;
  if (!secondary.empty()) caster_.intersect(secondary, blocked);

  for (std::size_t i = 0; i < n; ++i) {
    if (!hits[i].hit()) continue;
    TracedShade& s = shades[i];
    const Eigen::Vector3d& nc = seen[i];
    std::size_t next = first[i];
    double direct = 0.0;
    if (L == 0) {
      direct = std::abs(nc.dot(rays[i].direction.normalized()));  // headlight: never shadowed
    } else {
      for (std::size_t l = 0; l < L; ++l) {
        const double c = nc.dot(options_.lights[l].direction);
        if (!(c > 0)) continue;
        if (cast_shadows && blocked[next++].hit()) {
          s.shadowed |= 1u << l;
          continue;
        }
        direct += options_.lights[l].intensity * c;
      }
    }
    if (K > 0) {
      std::size_t occluded = 0;
      for (std::size_t k = 0; k < K; ++k, ++next)
        if (blocked[next].hit() && blocked[next].t < reach) ++occluded;
      s.occlusion = double(occluded) / double(K);
    }
    s.light = options_.ambient * (1.0 - s.occlusion) + (1.0 - options_.ambient) * direct;
  }
}

SampleFieldInterpolator::SampleFieldInterpolator(const PointSetSurface& surface, std::vector<double> values)
    : surface_(surface), values_(std::move(values)) {
  if (values_.size() != surface_.size())
    throw InvalidInputError("pss::SampleFieldInterpolator: " + std::to_string(values_.size()) + " values for " +
                            std::to_string(surface_.size()) + " samples");
}

double SampleFieldInterpolator::at(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d xl = surface_.toLocal(x);
  const PointSetSurface::SampleArrays a = surface_.samples();
  const std::vector<std::int32_t>& order = surface_.index().order();
  double sw = 0.0, sv = 0.0;
  visitKernel(surface_.options().kernel, [&](auto kernel) {
    surface_.index().forEachRange(xl, [&](std::uint32_t b, std::uint32_t e) {
      for (std::uint32_t k = b; k < e; ++k) {
        const double v = values_[order[k]];
        if (!std::isfinite(v)) continue;
        const Eigen::Vector3d r = xl - a.position(k);
        double s;
        if (a.mode == SupportMode::Ellipsoid) {
          s = (a.inverseTransform(k) * r).squaredNorm();
        } else {
          s = r.squaredNorm() / (a.radius[k] * a.radius[k]);
        }
        if (!(s < 1.0)) continue;
        const double w = decltype(kernel)::value(s);
        sw += w;
        sv += w * v;
      }
    });
  });
  return sw > 0 ? sv / sw : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace pss
