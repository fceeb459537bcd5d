#pragma once
// pss_tiles mesh: pss_mesh's options, the per-tile part files and the merge into one mesh
// (used by pss_tiles.cpp; the per-tile meshing is pss::tiles::meshTile).
#include "tool_support.h"

#include <pss/surface/pss_reconstruction.h>
#include <pss/tiles/tile_mesh.h>

#include <cstdint>
#include <string>
#include <vector>

namespace pss {
namespace tools {

/** pss_mesh's options as pss_tiles mesh takes them. */
struct TilesMeshOptions {
  PSSReconstructionOptions mesh;  // -grid_res -cell -iso -project -no_bias_correction (pss_tiles') -band -normal_k -orient_k
  bool grid_given = false, cell_given = false;
  bool orient = false;      // -orient: refused (a global step)
  bool mesh_option = false; // any of pss_mesh's own options was given (refused by project)
};

/** Adds pss_mesh's options (-grid_res -cell -iso -project -band -orient -normal_k -orient_k). */
void addTilesMeshOptions(OptionParser& parser, TilesMeshOptions& o);
/** The checks between them, as pss_mesh makes them (UsageError). */
void checkTilesMeshOptions(const TilesMeshOptions& o);
/** The input checks of mesh (InvalidInputError): normals on every point (pss_mesh would
 *  estimate and orient them over the whole cloud), at least 4 finite points. */
void checkTilesMeshInput(bool all_normals, std::uint64_t finite, const std::string& input);
/** The options' lines of pss_tiles -h. */
void printTilesMeshHelp();

/** Writes tile \a t's part (its float vertices and keys, its triangles) to \a path. */
void writeMeshPart(const std::string& path, const pss::tiles::TileMesh& t);
/** Reads a part written by writeMeshPart. \throws IOError */
pss::tiles::TileMeshPart readMeshPart(const std::string& path);

/** What writeTilesMesh wrote. */
struct TilesMeshSummary {
  std::size_t vertices = 0, triangles = 0, boundary_edges = 0, over_edges = 0;
};

/** Merges the parts \a paths (all in memory on this process) into the whole cloud's mesh and
 *  writes it to \a output as pss_mesh does (binary PLY unless \a ascii, VTK, OBJ), atomically.
 *  \throws InvalidInputError when the merge finds the tiles inconsistent or no triangle */
TilesMeshSummary writeTilesMesh(const std::vector<std::string>& paths, const std::string& output, bool ascii,
                                bool verbose);

}  // namespace tools
}  // namespace pss
