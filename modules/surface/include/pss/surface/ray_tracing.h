#pragma once
/** \file ray_tracing.h
 *  \brief Ray tracing of a point set surface: primary rays, shadow rays to directional lights
 *  and ambient occlusion, all on the exact surface through RayIntersection (the seed's
 *  conclusions name ray tracing with shadow and secondary rays as the next step; [SMI03]);
 *  and the interpolation of per-sample values on the surface, for colouring by a field.
 *
 *  Every secondary ray starts on the side of the surface the primary ray came from, lifted off
 *  the hit by RayTracingOptions::offset support radii, and uses the same root finder and
 *  validity rules as the primary rays, so a shadow is cast exactly by the surface that is
 *  drawn. The occlusion rays follow a fixed pattern (no randomness): the image is a function
 *  of the camera and the options alone, identical for any thread count. */
#include <pss/surface/pinhole_camera.h>
#include <pss/surface/point_set_surface.h>
#include <pss/surface/ray_intersection.h>

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace pss {

/** \brief A light at infinity. */
struct DirectionalLight {
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();  ///< towards the light, world frame (normalised on use)
  double intensity = 1.0;                                ///< scale of its Lambert term
};

/** \brief Options of RayTracer. */
struct RayTracingOptions {
  /** Lights; empty means one headlight (the light along each primary ray, which casts no
   *  visible shadow). */
  std::vector<DirectionalLight> lights;
  bool shadows = false;          ///< cast a shadow ray to every light from every lit hit
  int occlusion_rays = 0;        ///< ambient occlusion rays per hit (a fixed spiral pattern), 0 = off
  double occlusion_distance = 6.0;  ///< an occlusion ray counts when it hits within this x the typical radius
  double ambient = 0.15;         ///< ambient term, scaled by the unoccluded fraction with occlusion_rays > 0
  double offset = 0.05;          ///< secondary rays start this x the typical radius off the hit, on the seen side
};

/** \brief The lighting of one primary hit. */
struct TracedShade {
  double light = 0.0;         ///< ambient + sum of the lights' visible Lambert terms (0 on a miss)
  double occlusion = 0.0;     ///< fraction of occlusion rays that hit (0 without occlusion rays)
  std::uint32_t shadowed = 0; ///< bit l set when light l faces the hit but is blocked
};

/** \brief Shades primary hits by directional lights with exact hard shadows and optional
 *  ambient occlusion.
 *
 *  \code
 *  pss::RayIntersection caster(surface);
 *  pss::RayTracingOptions o;
 *  o.lights = {{Eigen::Vector3d(1, 1, 2), 1.0}};
 *  o.shadows = true;
 *  pss::RayTracer tracer(caster, o);
 *  std::vector<pss::RayHit> hits;
 *  std::vector<pss::TracedShade> shades;
 *  tracer.trace(camera.rays(), hits, shades);
 *  \endcode */
class RayTracer {
public:
  /** \throws InvalidInputError on negative counts, distances or offsets, or a zero light
   *  direction. The caster must outlive the tracer. */
  RayTracer(const RayIntersection& caster, const RayTracingOptions& options = RayTracingOptions());

  const RayTracingOptions& options() const { return options_; }

  /** \brief Intersects \a rays (in parallel, as RayIntersection::intersect) and shades each
   *  hit. \a hits and \a shades are resized to rays.size(); entry i depends on ray i alone. */
  void trace(const std::vector<Ray>& rays, std::vector<RayHit>& hits, std::vector<TracedShade>& shades) const;

  /** \brief The occlusion pattern: occlusion_rays unit directions about +z (a Fibonacci
   *  spiral, cosine-weighted), turned into each hit's frame. */
  const std::vector<Eigen::Vector3d>& occlusionPattern() const { return pattern_; }

private:
  const RayIntersection& caster_;
  RayTracingOptions options_;
  std::vector<Eigen::Vector3d> pattern_;
};

/** \brief Per-sample values interpolated on the surface with the surface's own weights:
 *  v(x) = sum_i theta_i(x) v_i / sum_i theta_i(x), the average that defines c(x) (eq. 8.2),
 *  applied to a field of the input cloud (intensity, curvature, a distance, ...). */
class SampleFieldInterpolator {
public:
  /** \a values in the order of the samples the surface was built from (input order).
   *  \throws InvalidInputError when the sizes differ. */
  SampleFieldInterpolator(const PointSetSurface& surface, std::vector<double> values);

  /** \brief v(x) at world point \a x; NaN where no support contains x or every value there is
   *  NaN (NaN values are skipped). */
  double at(const Eigen::Vector3d& x) const;

private:
  const PointSetSurface& surface_;
  std::vector<double> values_;
};

}  // namespace pss
