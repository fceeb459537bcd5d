#pragma once
/** \file mesh_checks.h
 *  \brief Topology and orientation checks of triangle meshes, shared by the meshing tests:
 *  edge counts (boundary, non-manifold, misoriented), the Euler characteristic, and faces
 *  turned against a known outward direction. */
#include <pss/surface/marching_cubes.h>

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace pss {
namespace test {

/** \brief Vertices, per-vertex normals and triangles (vertex indices). */
struct Mesh {
  std::vector<Eigen::Vector3d> v, n;
  std::vector<std::array<std::uint32_t, 3>> f;
};

/** \brief The same mesh as a pss::IndexedMesh gives it. */
Mesh fromIndexedMesh(const pss::IndexedMesh& m);

/** \brief Counts of a mesh's vertices, edges and faces, and of its defects. */
struct Topology {
  std::size_t V = 0, E = 0, F = 0;
  std::size_t boundary_edges = 0;     ///< in one face
  std::size_t nonmanifold_edges = 0;  ///< in three or more faces
  std::size_t misoriented_edges = 0;  ///< interior edges used twice in the same direction
  std::size_t degenerate_faces = 0;   ///< repeated vertex index
  std::size_t unused_vertices = 0;
  long euler() const { return long(V) - long(E) + long(F); }
  /** \brief One "[ measured ]" line with every count. */
  void print(const char* what) const;
  /** \brief No boundary, non-manifold or misoriented edge, no degenerate face, no unused vertex. */
  bool closedManifold() const {
    return boundary_edges == 0 && nonmanifold_edges == 0 && misoriented_edges == 0 && degenerate_faces == 0 &&
           unused_vertices == 0;
  }
};

Topology topology(const Mesh& m);

/** \brief Faces whose geometric normal (counter-clockwise order) does not point along
 *  \a outward evaluated at the face centre (e.g. away from the centre of a sphere). */
std::size_t inwardFaces(const Mesh& m, const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& outward);

}  // namespace test
}  // namespace pss
