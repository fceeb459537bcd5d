#pragma once
/** \file cell_complex.h
 *  \brief Point-sampled cell complexes (seed ch. 9, math.md section 10): points, curves and
 *  surface patches, each represented by samples, glued by explicit boundary references. The
 *  surface is the set of fixed points of the inductive projection P (eq. 9.1).
 *
 *  Per query point y and per cell M (math layer, see cell_complex.cpp and
 *  cell_projection.cpp):
 *  - 0-cells project to their point;
 *  - a d-cell (d = 1, 2) takes the projections q_j(y) of its boundary (d-1)-cells, forms the
 *    centroid (9.2) of its own samples (weight theta) and of the q_j (singular weight omega,
 *    9.3), the frame from the covariance (9.7), and iterates the almost-orthogonal local
 *    operator to its fixed point Q^inf(y) (curve: the line through c along the largest
 *    eigenvector; patch: the plane through c normal to the smallest);
 *  - the result is restricted to the half-spaces of the boundary (9.4, 9.5) or blended
 *    towards it (9.6). [recon] b_j points to the side of the cell's own samples (the seed:
 *    of c_M); within h of a corner of a patch (a point ending two of its curves) to the side
 *    found there at build(), and at a reflex corner the patch is the union of the two
 *    half-spaces, so a notch stays empty and the patch around it whole; where none of the
 *    cell's own samples is in reach, its candidate is the nearest boundary projection.
 *  The complex's projection picks the nearest candidate among the cells whose support holds
 *  y and repeats the sweep at the result until it stops moving.
 *
 *  A built complex is a solver object: build() validates it and sets up per-cell sample
 *  grids once; afterwards every query is const and safe to call from many threads, and a
 *  batch gives identical results for any thread count. */
#include <pss/common/status.h>
#include <pss/common/weight_kernels.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <limits>
#include <memory>
#include <vector>

namespace pss {
namespace detail {
class CellGrid;
}

/** \brief One sample of a cell. Optional directions are zero when absent. */
struct CellSample {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< p_i (a 0-cell: its point)
  /** Optional normal constraint (seed 9.3): on a curve sample, the normal prescribed for the
   *  patches bounded by the curve; on a 0-cell, the normal of a tangent plane that the
   *  curves ending there must meet (9.3.2). Zero = none. */
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  /** Optional tangent constraint (seed 9.3.1), on a 0-cell only: the tangent prescribed for
   *  the curves ending there. Zero = none. */
  Eigen::Vector3d tangent = Eigen::Vector3d::Zero();

  CellSample() = default;
  explicit CellSample(const Eigen::Vector3d& p) : position(p) {}
  CellSample(const Eigen::Vector3d& p, const Eigen::Vector3d& n) : position(p), normal(n) {}
};

/** \brief One cell M_i^d of the complex. */
struct Cell {
  int dim = 0;                     ///< 0, 1 or 2
  std::vector<CellSample> samples;  ///< at least one; a 0-cell exactly one (its point)
  double h = 0.0;                  ///< support radius of theta and omega in this cell, > 0
  std::vector<int> boundary;       ///< ids of the bounding (dim-1)-cells
  bool closed = false;             ///< a closed curve or surface (no boundary expected)
};

/** \brief How a cell is restricted by its boundary. */
enum class BoundaryMode {
  HalfSpace,   ///< eq. 9.4: reset to q_j where b_j^T (Q^inf - q_j) < 0 (the default; keeps P(x) = x on the cell)
  /** eq. 9.6: the candidate of the cell is still q_j outside a half-space (no geometry there),
   *  but the reference point a curve hands to the patches it bounds is blended,
   *  exp(-(h_j/h)^2) Q^inf + (1 - exp(-(h_j/h)^2)) q_j, so the patches are smooth across the
   *  planes through the curve's end points [recon: h_j / h for scale invariance; the blended
   *  point is used only as a reference, since it is a fixed point nowhere in h_j < 0]. */
  SmoothBlend
};

/** \brief Options of the cell-complex projection ([recon] where noted). */
struct CellComplexOptions {
  Kernel kernel = Kernel::Poly4;                       ///< theta of the cell samples (the surface's profile)
  BoundaryMode boundary_mode = BoundaryMode::HalfSpace;  ///< eq. 9.4 or eq. 9.6
  /** Centre the covariance (9.7) at the centroid c (default; exact planes and lines for any
   *  query) or at the query point as printed in the seed [recon, as the surface module]. */
  bool covariance_at_centroid = true;
  bool use_constraints = true;    ///< add the tangent / normal constraints of boundary samples to (9.7)
  int max_local_iterations = 30;  ///< iteration cap of the local operator Q (>= 1)
  double local_tolerance = 1e-10;  ///< local fixed point: step below this times the cell's h (> 0)
  int max_sweeps = 30;             ///< cap of the repeated inductive sweep (>= 1)
  double sweep_tolerance = 1e-10;  ///< complex fixed point: step below this times the landed cell's h (> 0)
  /** Relative eigen-gap (of the trace) below which a frame is degenerate. As the surface's:
   *  the closed-form 3x3 solver separates a nearly repeated pair only to ~sqrt(eps) of the
   *  trace, so a smaller threshold takes rounding noise for a frame (a patch weighted by
   *  collinear points only, next to its boundary curve, got an arbitrary normal at 1e-12). */
  double eigen_gap = 1e-6;
  int threads = 0;                 ///< OpenMP threads of the batch projection, 0 = all; results do not depend on it
};

/** \brief The outcome of projecting one point. */
struct CellProjection {
  PointStatus status = PointStatus::OutOfDomain;  ///< Ok, OutOfDomain, NoConvergence, Degenerate or InvalidInput
  Eigen::Vector3d point = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< P(x); NaN unless Ok / NoConvergence
  int cell = -1;  ///< id of the cell the point landed on (-1 if none)
  int dim = -1;   ///< its dimension
  /** Unit normal of a 2-cell result, NaN otherwise (sign arbitrary: the frame is unoriented). */
  Eigen::Vector3d normal = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  /** Unit tangent of a 1-cell result, NaN otherwise (sign arbitrary). */
  Eigen::Vector3d tangent = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  int sweeps = 0;  ///< inductive sweeps used
  /** Distance from the query point to the nearest candidate of the first sweep on a cell
   *  other than the winning cell and its closure (its boundary cells, recursively); infinity
   *  when there is none. The rest of the complex is about that far away: the ray
   *  intersection bounds the steps it takes beyond |P(x) - x| by it [recon]. */
  double other_distance = std::numeric_limits<double>::infinity();
};

/** \brief A point-sampled cell complex and its projection operator (seed ch. 9). */
class CellComplex {
public:
  CellComplex();
  ~CellComplex();
  CellComplex(const CellComplex&);
  CellComplex& operator=(const CellComplex&);
  CellComplex(CellComplex&&) noexcept;
  CellComplex& operator=(CellComplex&&) noexcept;

  /** \brief Appends \a cell and returns its id (0, 1, ...). Invalidates a previous build(). */
  int addCell(Cell cell);
  /** \brief Appends a 0-cell at \a p with support radius \a h. */
  int addPoint(const Eigen::Vector3d& p, double h);

  int size() const { return static_cast<int>(cells_.size()); }
  const Cell& cell(int id) const;
  const std::vector<Cell>& cells() const { return cells_; }

  /** \brief Throws pss::InvalidInputError naming the first bad cell: a dangling boundary
   *  reference, a d-cell bounded by a cell not of dimension d - 1, a cycle of boundary
   *  references, a cell without samples (a 0-cell with other than one), a non-finite sample,
   *  a non-positive or non-finite h, or a dimension outside 0..2. */
  void validate() const;

  void setOptions(const CellComplexOptions& options);
  const CellComplexOptions& options() const { return options_; }

  /** \brief validate(), check the options, then set up the per-cell sample grids and
   *  bounding boxes. Needed before any projection. O(total samples log). */
  void build();
  bool built() const { return built_; }

  /** \brief The inductive projection (9.1) onto the whole complex, repeated at its result
   *  until it moves less than sweep_tolerance x h. Const, thread-safe. Throws
   *  InvalidInputError when not built. */
  CellProjection project(const Eigen::Vector3d& x) const;
  /** \brief The same restricted to cell \a id and its closure (its boundary cells,
   *  recursively). The result may land on a boundary cell of \a id. */
  CellProjection projectOntoCell(int id, const Eigen::Vector3d& x) const;
  /** \brief project() for every column of \a points, in parallel (options().threads);
   *  identical results for any thread count. */
  std::vector<CellProjection> projectPoints(const Eigen::Ref<const Eigen::Matrix3Xd>& points) const;

  /** \brief The axis-aligned box of cell \a id after build(): its samples and its boundary
   *  cells' boxes, expanded by its h. Every projection onto the cell lies inside it. */
  void cellBounds(int id, Eigen::Vector3d& lo, Eigen::Vector3d& hi) const;

private:
  struct Query;
  void requireBuilt(const char* function) const;
  CellProjection projectImpl(const Eigen::Vector3d& x, int only_cell) const;

  std::vector<Cell> cells_;
  CellComplexOptions options_;
  bool built_ = false;
  std::vector<int> order_;                            // cells sorted by dimension, then id
  std::vector<Eigen::Vector3d> box_min_, box_max_;   // per cell, including boundary cells, expanded by h
  std::vector<std::shared_ptr<const detail::CellGrid>> grids_;  // per cell, immutable after build()
  std::vector<char> has_normals_;                     // per cell: a sample carries a normal constraint
  /** A point where two boundary curves of a patch meet, with the patch's side of each curve
   *  there (in the patch's plane at the point, normal to the curve) and whether the patch's
   *  angle there exceeds 180 degrees. */
  struct PatchCorner {
    int point = -1;
    int curve[2] = {-1, -1};
    Eigen::Vector3d side[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
    bool reflex = false;
  };
  std::vector<std::vector<PatchCorner>> corners_;  // per cell (patches only), after build()
  void findCorners(int patch);
};

}  // namespace pss
