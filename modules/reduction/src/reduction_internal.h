#pragma once
// Internal helpers of the reduction module shared by its sources.
#include <pss/reduction/variational_reduction.h>

#include <limits>
#include <vector>

namespace pss {
namespace detail {

/** The points of every region in ascending index order (a counting sort of the labels). */
struct RegionIndex {
  std::vector<int> offsets;  ///< members of region j: members[offsets[j] .. offsets[j + 1])
  std::vector<int> members;
  RegionIndex(const std::vector<int>& labels, std::size_t regions);
  std::size_t size(std::size_t j) const { return static_cast<std::size_t>(offsets[j + 1] - offsets[j]); }
};

/** Collects R_j+ = R_j u neighbours(R_j) of region \a j into \a out (R_j first, then the added
 *  neighbours in order of discovery). \a stamp is a per-thread array of one int per point,
 *  \a mark a value not used in it before. */
void regionPlus(const ReductionPoints& points, const RegionIndex& regions, std::size_t j, std::vector<int>& stamp,
                int mark, std::vector<int>& region, std::vector<int>& out);

/** What the loop knows about one region under its current proxy. */
struct RegionStats {
  double cost = 0.0;       ///< sum of E(i, j)
  double energy = 0.0;     ///< L^{2,1}: sum A_i ||n_i - N_j||^2
  double l2 = 0.0;         ///< sum A_i (N_j . u)^2
  double distance = 0.0;   ///< area-weighted mean |N_j . u|
  int best = -1;           ///< argmin E(i, j): the flooding seed
  int worst = -1;          ///< argmax E(i, j): where a new proxy goes (ProxyInsertion::Energy)
  int farthest = -1;       ///< argmax ||u|| over the points within 3 x distance of the plane: where a new proxy goes
  double l1 = 0.0;         ///< sum w_i |N_j . u|, w_i the RankWeight (the rank of ProxyInsertion::Distance)
  double weight = 0.0;     ///< sum w_i (the size measure of ProxyReductionOptions::max_region_size)
  std::size_t size = 0;
};

/** Proxies, their flooding seeds, the partition and its statistics. */
struct LoopState {
  std::vector<ProxyShape> proxies;
  std::vector<int> seeds;
  std::vector<int> labels;
  std::vector<RegionStats> stats;
  double energy = std::numeric_limits<double>::infinity();
};

/** A region that may get a new proxy: ordered by tier (oversized regions first), then value. */
struct SplitCandidate {
  int region = -1;
  int tier = 0;
  double value = 0.0;
  int site = -1;  ///< the point that seeds the new proxy
  bool operator<(const SplitCandidate& o) const {
    return tier != o.tier ? tier > o.tier : (value != o.value ? value > o.value : region < o.region);
  }
};

/** First proxies: one per connected component of the graph and up to \a count in all
 *  (ProxySeeding::FarthestPoint or Random), with spherical supports of the mean region size. */
void seedProxies(const ReductionPoints& points, const ProxyReductionOptions& o, std::size_t count, LoopState& st,
                 int threads);

/** The split candidates of an insertion round, best first (oversized regions, then
 *  ProxyInsertion's measure; with an error target the regions above it). \a mean_weight is
 *  the mean RankWeight sum of a region at the target count (0: no size tier). */
std::vector<SplitCandidate> splitCandidates(const ProxyReductionOptions& o, const LoopState& st, double mean_weight);

/** Adds up to \a add proxies at the split sites of \a order (several per region where one
 *  holds much of the error) and moves o.teleport proxies from the cheapest regions to the next
 *  candidates. \a size_limit: oversized regions are split first while their weight per piece
 *  is above it. Returns the number added. */
std::size_t insertProxies(const ReductionPoints& points, const ProxyReductionOptions& o, LoopState& st, std::size_t add,
                          const std::vector<SplitCandidate>& order, double size_limit, int threads);

}  // namespace detail
}  // namespace pss
