#pragma once
// Internal helpers of the reduction module shared by its sources.
#include <pss/reduction/variational_reduction.h>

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

}  // namespace detail
}  // namespace pss
