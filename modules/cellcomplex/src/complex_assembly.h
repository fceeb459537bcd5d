#pragma once
// Internal: the last step shared by the conversions to a complex (complexFromMesh,
// complexFromLabels): the monotone rule of the support radii and the validated complex.
#include <pss/cellcomplex/cell_complex.h>

#include <algorithm>
#include <utility>
#include <vector>

namespace pss {
namespace detail {

/** \a cells: n0 points, then n1 curves, then the patches. Every point's h becomes at least
 *  that of the curves it bounds (the curves already have at least that of their patches), so
 *  the support of a boundary cell never ends inside the support of a cell it bounds; then the
 *  cells make a complex, validated (not built). */
inline CellComplex assembleComplex(std::vector<Cell>& cells, int n0, int n1) {
  for (int k = 0; k < n1; ++k)
    for (int b : cells[std::size_t(n0 + k)].boundary)
      cells[std::size_t(b)].h = std::max(cells[std::size_t(b)].h, cells[std::size_t(n0 + k)].h);
  CellComplex cc;
  for (Cell& c : cells) cc.addCell(std::move(c));
  cc.validate();
  return cc;
}

}  // namespace detail
}  // namespace pss
