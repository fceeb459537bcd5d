#pragma once
/** \file cell_complex_io.h
 *  \brief The point-sampled cell complex file (math.md section 10): PLY with a `vertex`
 *  element (x y z, nx ny nz, optional tx ty tz, int cell) and a `cell` element (uchar dim,
 *  uchar closed, float h, list int boundary), marked by the header comment `psc_version 1`.
 *
 *  Samples belong to the cell their `cell` property names, in file order; a zero normal or
 *  tangent means none. Written atomically like saveCloud (temporary file, fsync, rename).
 *  Reading accepts float or double scalars, any order of the properties, ascii or
 *  binary_little_endian, and unknown scalar properties (skipped).
 *
 *  \code
 *  pss::io::saveCellComplex("fandisk.psc.ply", complex);
 *  pss::CellComplex cc = pss::io::loadCellComplex("fandisk.psc.ply");  // validated, not built
 *  cc.build();
 *  \endcode */
#include <pss/cellcomplex/cell_complex.h>

#include <string>

namespace pss {
namespace io {

/** \brief How saveCellComplex writes. */
struct SaveCellComplexOptions {
  bool binary = true;          ///< binary_little_endian (else ascii)
  bool double_precision = false;  ///< write x..tz and h as double (the suggested format has float)
};

/** \brief Writes \a complex (validated first) to \a path as a cell-complex PLY, atomically.
 *  \throws InvalidInputError when the complex does not validate (the message names the cell)
 *  \throws IOError when the file cannot be written */
void saveCellComplex(const std::string& path, const CellComplex& complex,
                     const SaveCellComplexOptions& options = SaveCellComplexOptions());

/** \brief Reads a cell-complex PLY; the result is validated (not built).
 *  \throws IOError naming the file and the problem: missing file, not PLY, no `psc_version 1`
 *  comment, missing element or property, a vertex naming a cell that does not exist,
 *  truncated or malformed data
 *  \throws InvalidInputError when the complex read does not validate (names the cell) */
CellComplex loadCellComplex(const std::string& path);

}  // namespace io
}  // namespace pss
