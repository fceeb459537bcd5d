#pragma once
/** \file adaptive_display.h
 *  \brief Adaptive image/object-space sampling for display (seed ch. 10, math.md section
 *  "Adaptive sampling for display"): rays at the corners of image-space query quads, valid
 *  quads (bilinear object-space patches with corner normals) where the surface is smooth
 *  enough, a size-limited quad queue reused in new views, a test map of the uncovered pixels,
 *  and temporary quads over small gaps. The class works without a window: it returns the
 *  quads a GPU would draw, the rays it cast, and a software-shaded image of them. */
#include <pss/display/quad_raster.h>
#include <pss/surface/pinhole_camera.h>
#include <pss/surface/ray_intersection.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <deque>
#include <limits>
#include <vector>

namespace pss {

/** \brief Options of AdaptiveDisplaySampler ([recon]: the seed gives the rules, not the numbers). */
struct DisplayOptions {
  int root_size = 16;               ///< side of the root query quads in pixels (>= 1)
  double normal_angle = 40.0;       ///< degrees: the corner normals of a valid quad agree pairwise within this
  double centre_normal_angle = 8.0; ///< degrees: the centre ray's normal within this of the interpolated normal
  /** Degrees: a depth jump when an edge of the quad leaves a corner's tangent plane by more
   *  than this angle (|n . e| > sin(angle) |e|); relative to the quad's size, and blind to a
   *  smooth slope, which keeps its chords in the tangent planes. */
  double jump_angle = 30.0;
  double epsilon = 0.0;             ///< object space: the centre hit within this of the patch centre; 0 = epsilon_pixels x the pixel footprint there
  double epsilon_pixels = 0.5;      ///< the automatic epsilon in pixels (> 0)
  /** A partly covered quad with at least this fraction of its pixels uncovered is queried as
   *  a whole (its children sorted by the test map again); (0, 1], 1 = only fully uncovered
   *  quads (on the sphere of pss_bench display, 0.5 casts 13 % more rays per orbit frame). */
  double query_fraction = 1.0;
  /** A partly covered one-pixel quad (four pixels) with at least this many uncovered pixels is
   *  queried as a whole, so that it can become a valid quad and close the gap for later views;
   *  with fewer, its uncovered pixels cast rays alone and stay uncovered in the next view. */
  int whole_pixels = 2;
  /** A quad whose rays all miss is empty; but when one of them passed a sample's bounding
   *  volume (RayHit::segments > 0), a quad larger than this many pixels splits, so that thin
   *  pieces of surface between the rays are found; 0 = down to one pixel, a large value = off. */
  int near_miss_size = 8;
  /** Near the boundary of a bounded surface (section 6) its valid region can end between the
   *  rays of a quad: a quad any of whose rays hits with an off-center value ||c'(x)|| above
   *  boundary_off_center x the limit (1 - eps) is valid only when its sides are at most
   *  boundary_size pixels, so that it does not reach beyond the surface in later views [recon];
   *  boundary_off_center >= 1 = off. */
  double boundary_off_center = 0.6;
  int boundary_size = 2;  ///< pixels (>= 1)
  std::size_t max_queue = 1u << 18;
  /** Rays whose pixels lie outside the screen rectangles of every sample's support (the
   *  surface is defined only inside them) are known misses and are not cast; query quads
   *  wholly outside are background, and so is every pixel there that an old quad reaches
   *  (it overshoots the surface). Conservative: the intersector would miss there. A
   *  view-space culling beyond the seed [recon]. */
  bool cull_by_bounds = true;
  /** Occluder probes (the seed's remedy for new occluders hidden by old quads): one ray per
   *  cell of this many pixels whose centre the old quads cover; a nearer hit or a miss there
   *  clears the cell for new query quads. 0 = off (the default: on the orbits of pss_bench
   *  display at 256 px, 16 px probes lifted bun0 from 29.3 to 29.7 dB only, math.md 11). */
  int probe_spacing = 0;
  /** A queued quad that now covers more than this times the image area it had when made (the
   *  surface turned towards the eye) leaves the queue, and its region is sampled again (>= 1;
   *  +inf = off). A view-dependent criterion beyond the seed [recon]; off by default: at 4 it
   *  lifted milk's orbit from 33.0 to 34.4 dB but cost the sphere 49 % more rays (math.md 11). */
  double max_stretch = std::numeric_limits<double>::infinity(); ///< size limit of the quad queue; the oldest quads leave first (>= 1)
  /** Temporary quads fill uncovered runs of up to this many pixels between two covered
   *  pixels of similar depth (in a row or a column) without rays; 0 = off. */
  int gap_size = 2;
  double gap_depth = 0.05;          ///< ... when the two depths differ by at most this fraction
  double ambient = 0.15;            ///< headlight shading as pss_render: ambient + (1 - ambient) |n . d|
  int threads = 0;                  ///< OpenMP threads of the per-quad work; 0 = all (results do not depend on it)
};

/** \brief Where a pixel of a DisplayFrame got its value. */
enum class PixelSource : std::uint8_t {
  Background = 0,  ///< nothing: no quad, no hit
  Ray = 1,         ///< its own ray, cast in this frame
  Quad = 2,        ///< a valid quad (reused or new)
  Temporary = 3    ///< a temporary quad over a small gap
};

/** \brief One ray cast in a frame: the pixel whose centre it passes, and its hit. */
struct DisplayRay {
  int x = 0, y = 0;
  RayHit hit;
};

/** \brief The result of one view. */
struct DisplayFrame {
  int width = 0, height = 0;
  std::vector<DisplayRay> rays;      ///< every ray cast for this view, in the order cast
  std::vector<DisplayQuad> quads;    ///< the valid quads drawn (reused from the queue first, then new ones)
  std::size_t reused_quads = 0;      ///< quads of the queue that passed the culling
  std::size_t new_quads = 0;         ///< valid quads made in this view (now at the back of the queue)
  std::size_t stale_quads = 0;       ///< queued quads dropped as stretched (max_stretch)
  std::size_t query_quads = 0;       ///< query quads evaluated (all levels)
  std::size_t lone_rays = 0;         ///< rays of the uncovered pixels of partly covered one-pixel quads (in rays)
  std::size_t temporary_pixels = 0;  ///< pixels filled by temporary quads
  std::vector<float> light;          ///< per pixel (row-major): headlight shading in [0, 1], NaN on background
  std::vector<float> depth;          ///< per pixel: depth along the view direction, +inf on background
  std::vector<PixelSource> source;   ///< per pixel
};

/** \brief Adaptive sampling for display (seed ch. 10). render() of a view:
 *  1. the queued quads are rasterised into the test map, culled when back-facing or when any
 *     corner normal faces away from the eye (the seed's stricter rule);
 *  2. temporary quads fill gaps of up to gap_size pixels;
 *  3. the root grid of root_size query quads is split where it is partly covered, down to
 *     one pixel; an uncovered query quad casts its corner rays and its centre ray, and becomes
 *     valid when all hit, the corner normals agree, no edge jumps in depth, and the centre hit
 *     lies within epsilon of the bilinear patch's centre (normal within centre_normal_angle);
 *     otherwise it splits, down to one pixel (whose four corners are then pixels with rays);
 *     a quad whose rays all miss is empty. A partly covered one-pixel quad is queried whole when
 *     at least whole_pixels of its four pixels are uncovered, else they cast rays alone;
 *  4. the new valid quads join the back of the queue (the oldest leave beyond max_queue).
 *  Rays go through the given RayIntersection in batches, one per quad-tree level (in
 *  parallel); the output is the same for any thread count. Cost per view: the rays, plus a
 *  rasterisation of the queue (O(quads + covered pixels)). */
class AdaptiveDisplaySampler {
public:
  /** \throws InvalidInputError on invalid options. The caster must outlive the sampler. */
  explicit AdaptiveDisplaySampler(const RayIntersection& caster, const DisplayOptions& options = DisplayOptions());

  const DisplayOptions& options() const { return options_; }

  /** \brief Samples and shades the view of \a camera (width and height >= 2), reusing and
   *  then extending the quad queue. \throws InvalidInputError on a smaller image. */
  DisplayFrame render(const PinholeCamera& camera);

  /** \brief The quad queue, oldest first. */
  const std::deque<DisplayQuad>& queue() const { return queue_; }

  /** \brief Empties the queue (the next view starts from scratch). */
  void clear() { queue_.clear(); }

private:
  const RayIntersection& caster_;
  DisplayOptions options_;
  std::deque<DisplayQuad> queue_;
  std::uint64_t frame_ = 0;
};

/** \brief PSNR in dB of two 8-bit images of the same size (any channel count): 10 log10(255^2 /
 *  MSE); +inf when they are equal. \throws InvalidInputError on different or zero sizes. */
double psnr(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b);

/** \brief pss_render's colours: base x light per pixel, \a background where light is NaN;
 *  3 bytes per pixel, row-major. */
std::vector<std::uint8_t> shadeRgb(const std::vector<float>& light, const double base[3],
                                   const unsigned char background[3]);

}  // namespace pss
