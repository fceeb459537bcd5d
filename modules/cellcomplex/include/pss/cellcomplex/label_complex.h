#pragma once
/** \file label_complex.h
 *  \brief A cell complex from a segmented point cloud: a label per point names its patch, and
 *  the curves and corners are fitted where the labels meet (issue 14; the conventions of
 *  mesh_complex.h, math.md section 10).
 *
 *  Steps (all [recon]); s_L is the sample spacing of label L, distances below are in spacings:
 *  0. optionally (smoothing_passes > 0) a majority vote of each point's k nearest neighbours
 *     cleans isolated wrong labels;
 *  1. per label: its points; s_L = the median over its points of d_k sqrt(pi / k), d_k the
 *     distance to the k-th nearest point of the same label (k = k_neighbors; on a square grid
 *     of spacing s about 1.1 s, the mean edge length of its triangulation, as mesh_complex's
 *     h uses); normals as given, else the smallest eigenvector of the covariance of the point
 *     and its k same-label neighbours, so that no normal is smeared across a crease. A label
 *     with fewer than min_points points is an error (InvalidInputError naming it): a patch
 *     that small cannot be fitted, and silently dropping it would open a hole in the complex.
 *     The label surface used below is the point set surface of the label's points alone
 *     (math.md section 2): at y, the centroid c(y) with weights theta(|y - p| / h_L), poly4,
 *     h_L = h_factor s_L, and the normal n(y) = the dominant eigenvector of the weighted
 *     sum of n_i n_i^T of the points' normals (variant (b1): next to a crease the support is
 *     a strip of a few rows, whose position covariance under noise is nearly that of a line);
 *     where fewer than 3 points are within h_L (the tip of a narrow label) with 2 h_L;
 *  2. curves: a point p of label A whose nearest point q of label B lies within
 *     meet_distance x s_B seeds the pair (A, B) at (p + q) / 2, for s_A <= s_B (the denser
 *     label's points seed; equal spacings: the smaller label index; every label is searched
 *     at its own scale, so a sparse label does not widen every search). A seed moves to the
 *     intersection of the two label surfaces: at y both local planes (c_A(y), n_A(y)) and
 *     (c_B(y), n_B(y)) are fitted and y moves to the nearest point of their line of
 *     intersection, until the step is below 1e-12 h (one step on planes: exact creases; the
 *     intersection of the two smooth surfaces in general). Where the two normals are within
 *     min_crease_angle_deg of each other (a tangent join: the line is ill-conditioned) y
 *     moves instead to the mean of its projections onto the two planes. A seed that leaves
 *     either support, does not converge or ends farther than meet_distance x s from its start
 *     is dropped. The curve samples are thinned greedily (seed order) to curve_spacing x s
 *     apart;
 *  3. corners: a curve sample of (A, B) with a point of a third label C within
 *     meet_distance x s_C is a candidate of the triple (A, B, C); the candidates of a triple are
 *     clustered (links of 2 meet_distance x s) and each cluster moves to the intersection of
 *     the three surfaces (the least-squares point of the local planes, refitted until the
 *     step is below 1e-12 h); corners closer than one spacing are merged and refitted with
 *     all their labels (four or more labels: the least-squares point). Every corner is a
 *     0-cell;
 *  4. curve cells: the samples of a pair within one spacing of one of its corners (a corner
 *     whose labels include both) are dropped; the rest are linked within
 *     3 x curve_spacing x s (never across a corner) into connected components, each ordered
 *     along the diameter path of its minimum spanning tree (samples off that path are
 *     dropped). The path is split at the corners it passes; a piece between two corners is
 *     a 1-cell bounded by them; a piece ending away from any corner gets its extreme sample as
 *     a new 0-cell (short spills past a corner, up to the linking distance, are dropped); a
 *     component without corners whose ends meet is a closed 1-cell; a closed component through
 *     one corner is split at its middle sample (a new 0-cell), as in mesh_complex; a sample
 *     where the path turns by more than corner_angle_deg (the chords to the samples two steps
 *     before and after it, the sharpest of a run, not within the binding distance of a
 *     corner) becomes a 0-cell as well, like a turning corner of a mesh chain;
 *  5. patches: one 2-cell per label (a label in several pieces is still one cell); samples =
 *     the label's points farther than patch_clearance x s_L from its boundary curves'
 *     polylines (corners included), with their normals, so that the noise at the crease does
 *     not pull the patch; a label with no such point keeps all its points. Its boundary = the
 *     curves of the pairs it belongs to; without curves it is a closed 2-cell;
 *  6. support radii: h_patch = h_factor x s_L; h_curve = max(h_factor x max(s_A, s_B), h of
 *     the patches it bounds); h_point = max(h_factor x the largest spacing of its labels, h of
 *     the curves it bounds): the monotone rule of mesh_complex.
 *  The seeds and label surfaces are evaluated in parallel (OpenMP); every result is the same
 *  for any thread count. The result validates (not built).
 *  A pcl::PointCloud<pcl::PointXYZL> / pcl::PointXYZLNormal overload is in
 *  label_complex_pcl.h. */
#include <pss/cellcomplex/cell_complex.h>

#include <Eigen/Core>

#include <array>
#include <vector>

namespace pss {

/** \brief Options of complexFromLabels() (distances in units of the label spacing s). */
struct LabelComplexOptions {
  double h_factor = 2.5;              ///< h = h_factor x spacing of the cell (> 0)
  int k_neighbors = 10;               ///< k of the spacing and of the PCA normals (>= 3)
  int min_points = 10;                ///< fewest points per label (>= 4; fewer is an error)
  double meet_distance = 2.0;         ///< labels meet where their points are closer than this (> 0)
  double curve_spacing = 0.8;         ///< thinning distance of the curve samples (> 0; s is ~1.1 grid steps)
  double patch_clearance = 0.75;      ///< patch samples keep this distance from the curves (>= 0)
  double min_crease_angle_deg = 5.0;  ///< below this the two normals meet tangentially, in [0, 90)
  double corner_angle_deg = 60.0;  ///< a curve turning by more than this (in degrees) gets a 0-cell there, in (0, 180]
  int max_iterations = 50;         ///< cap of the curve and corner iterations (>= 1)
  /** Passes of label smoothing before anything else (0 = none): every point takes the
   *  label held by strictly more of itself and its k_neighbors nearest points (all labels)
   *  than its own, so that isolated mislabelled points near a boundary (a segmentation's
   *  noise) do not pull the fits. It also erodes strips narrower than about two spacings. */
  int smoothing_passes = 0;
  int threads = 0;                 ///< OpenMP threads, 0 = all; results do not depend on it
};

/** \brief What complexFromLabels() found. Label indices count the distinct labels in
 *  ascending order of their values. */
struct LabelComplexInfo {
  int points = 0, curves = 0, patches = 0;       ///< cell counts n0 / n1 / n2
  std::vector<int> labels;                       ///< per label index: its value
  std::vector<double> spacing;                   ///< per label index: its spacing s_L
  std::vector<int> patch_cell;                   ///< per label index: its 2-cell
  std::vector<std::array<int, 2>> curve_labels;  ///< per 1-cell (id - n0): the two label values
  std::vector<std::vector<int>>
      point_labels;             ///< per 0-cell: the label values meeting there (empty: a curve's free end)
  std::vector<int> point_cell;  ///< per input point: the 2-cell it is a sample of, -1 if dropped near a curve
  int seeds = 0;                ///< curve seeds tried
  int seeds_dropped = 0;        ///< seeds that did not converge onto an intersection
  int relabelled = 0;           ///< label changes made by the smoothing passes
};

/** \brief Builds a cell complex (validated, not built) from \a points (3 x N) with a label
 *  per point and optional unit normals (3 x N; 3 x 0 = estimate them), following the steps
 *  of label_complex.h.
 *  \throws InvalidInputError on a size mismatch, a non-finite point or normal, a zero
 *  normal, fewer than two labels, a label with fewer than min_points points, or bad options */
CellComplex complexFromLabels(const Eigen::Ref<const Eigen::Matrix3Xd>& points, const std::vector<int>& labels,
                              const Eigen::Ref<const Eigen::Matrix3Xd>& normals,
                              const LabelComplexOptions& options = LabelComplexOptions(),
                              LabelComplexInfo* info = nullptr);

/** \brief The same with the normals estimated. */
CellComplex complexFromLabels(const Eigen::Ref<const Eigen::Matrix3Xd>& points, const std::vector<int>& labels,
                              const LabelComplexOptions& options = LabelComplexOptions(),
                              LabelComplexInfo* info = nullptr);

/** \brief The same with the labels as an Eigen vector (normals 3 x 0 = estimate them). */
CellComplex complexFromLabels(const Eigen::Ref<const Eigen::Matrix3Xd>& points,
                              const Eigen::Ref<const Eigen::VectorXi>& labels,
                              const Eigen::Ref<const Eigen::Matrix3Xd>& normals,
                              const LabelComplexOptions& options = LabelComplexOptions(),
                              LabelComplexInfo* info = nullptr);

}  // namespace pss
