#pragma once
/** \file trim.h
 *  \brief Trimming a patch of a cell complex by a closed curve drawn on it (seed Fig. 9.10,
 *  §9.4: "trimming curves ... defined by space curves attached to the smooth surface ... the
 *  intersections with the surface would yield the point samples for the definition of the
 *  curve").
 *
 *  Steps (all [recon]; the seed names the idea, not the procedure):
 *  1. the drawn curve (an ordered, closed polyline; it need not lie on the surface) is resampled
 *     at uniform arc length with spacing s and every sample is projected onto the patch
 *     (CellComplex::projectOntoCell); this is done twice, the second time along the projected
 *     polyline, so the spacing is uniform on the surface. Every sample must land on the patch
 *     and stay half the patch's median sample spacing away from its boundary cells: a curve that
 *     leaves the patch or touches its boundary is refused;
 *  2. the samples become a closed 1-cell. Each carries the patch's normal there as a normal
 *     constraint (seed 9.3), so the patches bounded by it keep the original tangent plane along
 *     it, and with TrimKeep::Both the two parts join tangent-continuously. Its support radius is
 *     max(h_factor x s, h of the patch): a boundary cell's support never ends inside the support
 *     of a cell it bounds, as in complexFromMesh();
 *  3. the patch's samples are split into the two sides of the curve: the samples within w of a
 *     curve sample (w = 0.75 x the neighbour radius r, r = 2 x the patch's median sample
 *     spacing, at least 1.25 s) are set aside; the others are joined into connected groups by
 *     the neighbour radius r (no such edge can cross the set-aside band) and each group takes
 *     the side given by the majority of its samples next to the band, by the sign of
 *     (n x t)^T (p - q) at the nearest curve sample q (tangent t along the curve, normal n of
 *     the patch there, carried along the curve so that it does not flip); the set-aside samples
 *     take the side of that sign themselves. A group that never comes near the curve joins the
 *     outside. Samples within half the patch's median spacing of the curve (its polyline) are
     dropped from both sides: a sample on the curve, or just beyond it where the curve's own
     bias moves the curve, would draw the centroid of a query beyond the curve across it and
     turn the half-space (9.4) round (as complexFromMesh() keeps only vertices off the sharp
     edges). The orientation of the curve does not matter:
 *     - the outside is the side that holds a sample nearest to the patch's boundary cells (the
 *       side the rest of the patch is attached to); a patch without boundary (a closed surface)
 *       has as its inside the side of fewer samples. TrimOptions::inside_hint overrides both:
 *       the inside is then the side of the patch sample nearest to the hint;
 *  4. the complex is rebuilt with the kept part(s):
 *     - TrimKeep::Inside: the patch keeps its inside samples, and the curve is its only
 *       boundary; cells that bounded only the patch (recursively: its curves and their points,
 *       when nothing else refers to them) are removed, and the ids of the others are mapped
 *       (TrimInfo::new_id);
 *     - TrimKeep::Outside: the patch keeps its outside samples, the curve joins its boundary
 *       (a hole);
 *     - TrimKeep::Both: the patch keeps the outside as for Outside, and a new patch (same h)
 *       holds the inside, bounded by the curve.
 *     The curve is the last cell, the new patch (Both) after it.
 *  The half-space restriction (9.4) of the patch at the new curve then ends the surface there.
 *  Concave curves are fine as long as the weighted centroid stays inside (seed §9.2.2); the
 *  curve should stay one support radius away from the patch's other boundaries and should not
 *  turn faster than about 1 / h. */
#include <pss/cellcomplex/cell_complex.h>

#include <Eigen/Core>

#include <limits>
#include <vector>

namespace pss {

/** \brief Which part of a trimmed patch is kept. */
enum class TrimKeep {
  Inside,   ///< the part enclosed by the curve (see trim.h for which side that is)
  Outside,  ///< the rest: the curve cuts a hole
  Both      ///< both, as two patches sharing the curve
};

/** \brief Options of trimPatch(). */
struct TrimOptions {
  TrimKeep keep = TrimKeep::Inside;
  /** Arc-length spacing of the curve's samples; 0 = the patch's median sample spacing. */
  double spacing = 0.0;
  /** Support radius of the curve in spacings (at least the patch's h is used). */
  double h_factor = 2.5;
  /** When finite, the inside is the side of the patch sample nearest to this point. */
  Eigen::Vector3d inside_hint = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
};

/** \brief What trimPatch() did. */
struct TrimInfo {
  int curve = -1;          ///< id of the new closed 1-cell in the result
  int patch = -1;          ///< id of the trimmed patch in the result
  int inside_patch = -1;   ///< with TrimKeep::Both: id of the new patch holding the inside; else -1
  int curve_samples = 0;   ///< samples of the new curve
  int inside_samples = 0;  ///< patch samples found inside the curve
  int outside_samples = 0;  ///< patch samples found outside
  int dropped_samples = 0;  ///< patch samples dropped for lying within half a spacing of the curve
  double spacing = 0.0;    ///< the curve's sample spacing s used
  /** Per cell id of the input: its id in the result, -1 if removed (TrimKeep::Inside only
   *  removes cells). */
  std::vector<int> new_id;
};

/** \brief Trims patch \a patch of \a complex by the closed polyline \a curve (3 x K, K >= 3,
 *  in order; the last point joins the first), see trim.h. The input is not changed; the result
 *  is validated and built, with the options of \a complex.
 *  \throws InvalidInputError when \a patch is not a 2-cell of \a complex, the curve has fewer
 *  than 3 points, a non-finite point or no length, would take over a million samples at the
 *  spacing, a curve sample does not land on the patch
 *  (the curve leaves it, or lies outside every support), the patch's normal flips along the
 *  curve (a non-orientable strip), either side holds fewer than 3 samples, or the options are
 *  bad. A complex that is not built is built on a copy first. */
CellComplex trimPatch(const CellComplex& complex, int patch, const Eigen::Ref<const Eigen::Matrix3Xd>& curve,
                      const TrimOptions& options = TrimOptions(), TrimInfo* info = nullptr);

}  // namespace pss
