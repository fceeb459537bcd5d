#pragma once
/** \file covariance_ellipsoid.h
 *  \brief Math layer of the covariance ellipsoids of clean samples (seed 8.3.1, math.md section 7).
 *
 *  One ellipsoid per sample p_i from its symmetrised k-nearest-neighbour set N_i:
 *    Sigma_i = |N_i|^{-1} sum_{j in N_i} (p_j - p_i)(p_j - p_i)^T        (8.11, about p_i)
 *    gamma_k = (2 + sqrt(k)) / (3 sqrt(k)), k = |N_i|                     (8.13)
 *    H_i = gamma_k^{-1/2} R_i Lambda_i^{1/2},  Sigma_i = R_i Lambda_i R_i^T  (8.14)
 *  so the half-axes are a_j = s sqrt(lambda_j / gamma_k) (s the global overlap scale).
 *  The normal axis is the smallest eigenvector; its half-axis is clamped (math.md section 7)
 *    a3 = max(s sqrt(lambda_3 / gamma_k), eta a2, c_s sagitta)
 *  because lambda_3 is only noise and a zero-thickness support gives no weight off the surface.
 *  The sagitta is the largest height of the surface over the tangential ellipse, from a
 *  least-squares osculating quadric h = (A u^2 + 2 B uv + C v^2) / 2 of the neighbours:
 *  max |eig(D Q D)| / 2 with Q = [A B; B C], D = diag(a1, a2). For a1 = a2 this is the
 *  a1^2 k_max / 2 of math.md; for a cylinder ellipse long along the axis it is a2^2 / (2R),
 *  not a1^2 / (2R), which would make the ellipsoid needlessly thick.
 *  Then, where fewer than min_coverage of N_i lie inside, the ellipsoid is enlarged uniformly
 *  until they do (see CovarianceEllipsoidOptions::min_coverage).
 *  Ellipsoids with a2 / a1 >= sphere_ratio become spheres of radius a1 (conservative).
 *  With CovarianceEllipsoidOptions::sectors, all of the above runs on the sector neighbourhood. */
#include <pss/common/large_buffer.h>
#include <pss/common/ellipsoid.h>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <vector>

namespace pss {

/** \brief Options of the covariance ellipsoid estimation. */
struct CovarianceEllipsoidOptions {
  double normal_axis_ratio = 0.5;  ///< eta: a3 >= eta * a2 (smaller = flatter ellipsoids; 0 disables)
  double sagitta_factor = 2.0;     ///< a3 >= sagitta_factor * sagitta of the tangential ellipse (0 disables)
  double sphere_ratio = 0.9;       ///< a2 / a1 >= this: replaced by a sphere of radius a1 (> 1 never)
  double scale = 1.0;              ///< global overlap scale s >= 1 applied to every half-axis
  /** Least fraction of N_i inside E_i: where eq. 8.14 covers less, all three half-axes are
   *  enlarged by the smallest common factor that reaches it (0 disables). Eq. 8.13 is derived
   *  in one dimension (gamma_inf = 1/3); on a surface the neighbours fill a disc (lambda = r^2/4),
   *  so eq. 8.14 alone covers only about half of N_i (measured: 0.51 on a plane grid, 0.48 on
   *  cylinder rings) and neighbouring supports barely overlap. */
  double min_coverage = 0.8;
  bool symmetrize = true;          ///< N_i = kNN(i) union { j : i in kNN(j) } (seed 8.3.1)
  /** Sector neighbourhood [recon] (0 = off, the seed's estimation; else >= 3): Sigma_i of
   *  eq. 8.11 over the sector_count nearest of N_i in each of this many equal angular sectors
   *  of the tangent plane (the plane of Sigma over all of N_i), instead of over all of N_i.
   *  kNN sets are balls: on a sampling denser in one direction than in the other they hold
   *  mostly the dense direction's points, so their covariance is long along the dense one (or
   *  degenerate when no other row is reached). The sector set holds the nearest neighbours in
   *  every direction, so the ellipse spans the local spacing in each: long where the samples
   *  are sparse, short where they are dense, which is the compact representation of seed 8.2
   *  (a cylinder from rings far apart, Fig. 8.8). min_coverage then applies to the sector set.
   *  8 sectors of 2 suit grids and scans. */
  int sectors = 0;
  int sector_count = 2;            ///< neighbours kept per sector (>= 1)
  bool orient = true;              ///< without input normals: consistent orientation by MST propagation
  int threads = 0;                 ///< OpenMP threads, 0 = all (results do not depend on it)
};

/** \brief Neighbour lists in compressed form: the neighbours of sample i are
 *  indices[offsets[i] .. offsets[i + 1]). */
struct NeighborGraph {
  LargeVector<int> offsets{0};
  LargeVector<int> indices;
  std::size_t size() const { return offsets.size() - 1; }
  const int* begin(std::size_t i) const { return indices.data() + offsets[i]; }
  const int* end(std::size_t i) const { return indices.data() + offsets[i + 1]; }
  std::size_t degree(std::size_t i) const { return static_cast<std::size_t>(offsets[i + 1] - offsets[i]); }
  std::vector<std::vector<int>> toLists() const;
  static NeighborGraph fromLists(const std::vector<std::vector<int>>& lists);
};

/** \brief The symmetrised neighbour graph N_i = kNN(i) u { j : i in kNN(j) } in compact form:
 *  the kNN lists as they are, a flag per entry (self, repeats and out-of-range entries are
 *  dropped), and, per sample, the reverse edges that its own kNN list lacks. About a third of
 *  the memory of the materialised union, and nothing to merge: N_i is the kept entries of
 *  kNN(i) followed by extra(i). Indices are those of the working order of the estimation;
 *  \a order maps them back to the caller's (empty = the same). */
struct SymmetricNeighborGraph {
  NeighborGraph knn;
  LargeVector<unsigned char> keep;       ///< per entry of knn.indices: non-zero = part of N_i
  LargeVector<int> extra_offsets{0};     ///< CSR offsets of the extra reverse edges
  LargeVector<int> extra;                ///< extra(i) ascending
  LargeVector<int> order;                ///< working index -> caller index (empty: identity)

  std::size_t size() const { return knn.size(); }
  /** Calls f(j) for every j in N_i (working indices): kNN order first, then extra(i). */
  template <class F>
  void forEach(std::size_t i, F&& f) const {
    const int o = knn.offsets[i], e = knn.offsets[i + 1];
    for (int a = o; a < e; ++a)
      if (keep[a]) f(knn.indices[a]);
    if (!extra.empty())
      for (int a = extra_offsets[i]; a < extra_offsets[i + 1]; ++a) f(extra[a]);
  }
  /** The neighbour lists in the caller's indices, each sorted ascending. */
  std::vector<std::vector<int>> toLists() const;
};

/** \brief Outcome of one estimate. */
enum class EllipsoidStatus {
  Ok,          ///< anisotropic ellipsoid
  Sphere,      ///< replaced by a sphere (a2 / a1 >= sphere_ratio)
  Degenerate   ///< fewer than 3 neighbours, or neighbours (nearly) collinear or identical
};

/** \brief One estimated ellipsoid and what was learnt on the way. */
struct EllipsoidEstimate {
  Ellipsoid ellipsoid;                        ///< centre p_i, frame [t1 t2 n], a1 >= a2, a3
  EllipsoidStatus status = EllipsoidStatus::Degenerate;
  int neighbors = 0;                          ///< k = |N_i|
  double sagitta = 0.0;                       ///< height of the surface over the tangential ellipse
  double k_max = 0.0;                         ///< largest |principal curvature| of the fitted quadric
  double coverage_scale = 1.0;                ///< enlargement applied for min_coverage (1 = none)
};

/** \brief gamma_k of eq. 8.13 (gamma_1 = 1, gamma_inf = 1/3). */
double covarianceGamma(int k);

/** \brief Estimates the ellipsoid of one sample (eq. 8.11-8.14 and the clamps above).
 *  \param[in] p          the sample p_i (the centre; Sigma is taken about it, not the mean)
 *  \param[in] neighbors  the positions p_j of N_i, one per column (p_i itself excluded)
 *  \param[in] options    clamps, sphere threshold and scale
 *  The normal sign is arbitrary (see orientEllipsoidNormals). Cost O(|N_i|). */
EllipsoidEstimate estimateCovarianceEllipsoid(const Eigen::Vector3d& p, const Eigen::Ref<const Eigen::Matrix3Xd>& neighbors,
                                              const CovarianceEllipsoidOptions& options = CovarianceEllipsoidOptions());

/** \brief Flips n (and t2, keeping the frame right-handed) of every estimate so that it
 *  agrees with the reference normal of the same sample (skipped where a reference is zero). */
void orientEllipsoidNormals(std::vector<EllipsoidEstimate>& estimates, const std::vector<Eigen::Vector3d>& reference);

/** \brief Consistent orientation without reference normals (Hoppe et al. 1992): per
 *  connected component of \a graph, the sample with the largest z gets n_z >= 0, then the
 *  orientation is propagated along a minimum spanning tree of edge cost 1 - |n_i . n_j|
 *  (Prim's algorithm over a bucket queue: costs quantised to 1024 levels of the angle, so the
 *  tree is minimal up to one level; serial, hence deterministic); each new sample is flipped to
 *  agree with its tree parent. Degenerate samples are skipped. Cost O(E), serial. */
void propagateEllipsoidOrientation(std::vector<EllipsoidEstimate>& estimates, const std::vector<Eigen::Vector3d>& positions,
                                   const NeighborGraph& graph);

/** \brief N_i = kNN(i) union { j : i in kNN(j) }, each list sorted ascending (the same lists as
 *  pss::symmetrize, built through a CSR reverse index and in parallel). */
NeighborGraph symmetrizeNeighborGraph(const NeighborGraph& knn, int threads = 0);

/** \brief k nearest neighbours (self excluded) of every position: a uniform grid of Morton
 *  blocks with the cell edge near the typical k-th neighbour distance (exact; isolated queries,
 *  and those whose neighbours lie beyond three rings of cells, are answered by a scan of all
 *  samples when few, else by a nanoflann k-d tree). The neighbours are
 *  the k smallest (squared distance rounded up to float, index in Morton order), so equal
 *  distances are broken the same way for any thread count. Every list holds exactly k
 *  entries, sorted by distance.
 *  \throws InvalidInputError when k < 1 or k >= positions.size(). */
NeighborGraph kNearestNeighborGraph(const std::vector<Eigen::Vector3d>& positions, int k, int threads = 0);

/** \brief The whole pipeline on plain data: kNN graph (or the given one), symmetrisation,
 *  per-sample estimates in parallel, orientation from \a normals (when not empty) or by
 *  propagation (options.orient). The work runs in Morton order of the samples (unless \a knn
 *  is given); the propagation there is parallel: the walk of propagateEllipsoidOrientation
 *  within fixed blocks of 16384 samples of that order, then the blocks' trees joined by
 *  Kruskal over the edges between blocks (cheapest first, signs by union-find with parity),
 *  and the highest sample of each connected component pointing up. Results do not depend on
 *  the thread count.
 *  \param[in] positions samples (finite)
 *  \param[in] normals   reference normals, one per sample, or empty
 *  \param[in] k         neighbours per sample (>= 3)
 *  \param[in] knn       precomputed kNN lists (one per sample, self excluded) or null
 *  \throws InvalidInputError on an empty set, k < 3, k >= size, non-finite positions or a
 *  normals/knn size mismatch. */
namespace detail {
/** \brief Receiver of the estimates of the pipeline below, so that callers with an output of
 *  their own (the PCL adapter's cloud) need no intermediate array of EllipsoidEstimate. */
class EllipsoidSink {
public:
  virtual ~EllipsoidSink() = default;
  /** The estimate of caller index i, oriented by the reference normals when there are any;
   *  called once per index, from several threads at once. */
  virtual void put(int i, const EllipsoidEstimate& estimate) = 0;
  /** Flip n and t2 of caller index i (propagated orientation); called after every put(),
   *  serially, at most once per index. */
  virtual void flip(int i) = 0;
};

/** \brief A sink into a vector of estimates, one per caller index. */
class EstimateVectorSink : public EllipsoidSink {
public:
  explicit EstimateVectorSink(std::size_t n) : out(n) {}
  void put(int i, const EllipsoidEstimate& estimate) override;
  void flip(int i) override;
  std::vector<EllipsoidEstimate> out;
};

/** \brief estimateCovarianceEllipsoids into a sink; the graph, when asked for, is moved out
 *  in compact form. Same checks and exceptions. */
void estimateCovarianceEllipsoids(const std::vector<Eigen::Vector3d>& positions, const std::vector<Eigen::Vector3d>& normals,
                                  int k, const CovarianceEllipsoidOptions& options, const std::vector<std::vector<int>>* knn,
                                  EllipsoidSink& sink, SymmetricNeighborGraph* graph_out);
}  // namespace detail

std::vector<EllipsoidEstimate> estimateCovarianceEllipsoids(const std::vector<Eigen::Vector3d>& positions,
                                                            const std::vector<Eigen::Vector3d>& normals, int k,
                                                            const CovarianceEllipsoidOptions& options = CovarianceEllipsoidOptions(),
                                                            const std::vector<std::vector<int>>* knn = nullptr,
                                                            NeighborGraph* graph_out = nullptr);

}  // namespace pss
