#pragma once
// The tools' handling of cell-complex files (seed ch. 9, PLY with `comment psc_version 1`):
// pss_complex, and pss_render / pss_mesh when their input is a complex.
#include <pss/cellcomplex/cell_complex.h>

#include "camera_options.h"

#include <cstddef>
#include <string>

namespace pss {
namespace tools {

/** Whether \a path is a PLY whose header marks a cell complex (`comment psc_version`). */
bool isCellComplexFile(const std::string& path);

/** Loads and builds the complex at \a path (its errors name the file), with \a threads for its
 *  batch projections, and prints its cell counts. */
pss::CellComplex loadComplexFile(const std::string& path, int threads);

/** Writes the mesh of the complex at \a input (pss::meshCellComplex) to \a output (.ply, .vtk,
 *  .obj), atomically. Returns the exit code. */
int meshComplexFile(const char* tool, const std::string& input, const std::string& output, bool ascii, bool verbose);

/** Ray-casts the complex at \a input into the PNG \a output with the camera \a cam (frontmost
 *  hits, headlight shading, the patches coloured apart with \a cell_colours). Returns the exit
 *  code. */
int renderComplexFile(const char* tool, const std::string& input, const std::string& output, const CameraSettings& cam,
                      bool cell_colours, int threads);

/** Prints "P on patches, C on curves, Q on points" for counts by cell dimension (0, 1, 2). */
void printByDimension(const std::size_t count[3]);

/** The number of cells of dimension \a dim. */
int countDim(const pss::CellComplex& cc, int dim);

}  // namespace tools
}  // namespace pss
