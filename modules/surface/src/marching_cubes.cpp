#include <pss/common/detail/util.h>
#include "pss/surface/marching_cubes.h"

#include <pss/common/exceptions.h>
#include <pss/common/morton.h>

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <parallel/algorithm>
#include <string>

namespace pss {
namespace {

using Key = std::uint64_t;

// Morton keys of integer grid coordinates: sorted keys visit the band in a spatially coherent
// order, which keeps the surface's neighbourhood reuse effective during the corner evaluations.
Key encode(std::int64_t i, std::int64_t j, std::int64_t k) {
  return mortonEncode(static_cast<std::uint64_t>(i), static_cast<std::uint64_t>(j), static_cast<std::uint64_t>(k));
}
Eigen::Array3i decode(Key key) {
  return Eigen::Array3i(static_cast<int>(compactBits21(key)), static_cast<int>(compactBits21(key >> 1)),
                        static_cast<int>(compactBits21(key >> 2)));
}

/** Cube tables, built from the corner numbering c = x + 2y + 4z. Edge e = 4 a + m runs along
 *  axis a from its lower corner, m = bit_u + 2 bit_v with u = a+1, v = a+2 (mod 3). Face
 *  f = 2 a + s is the side s of axis a; its corners are listed counter-clockwise seen from
 *  outside the cube, and its edges follow that order. */
struct CubeTables {
  std::array<int, 12> edge_lower{};
  std::array<int, 12> edge_upper{};
  std::array<int, 12> edge_axis{};
  std::array<unsigned, 12> edge_faces{};  // bit mask of the two faces holding the edge
  std::array<std::array<int, 4>, 6> face_corners{};
  std::array<std::array<int, 4>, 6> face_edges{};
  std::array<std::array<int, 8>, 8> edge_of{};  // edge between two corners, -1 if none

  CubeTables() {
    for (auto& row : edge_of) row.fill(-1);
    for (int a = 0; a < 3; ++a) {
      const int u = (a + 1) % 3, v = (a + 2) % 3;
      for (int m = 0; m < 4; ++m) {
        const int e = 4 * a + m;
        const int bu = m & 1, bv = m >> 1;
        edge_lower[e] = (bu << u) | (bv << v);
        edge_upper[e] = edge_lower[e] | (1 << a);
        edge_axis[e] = a;
        edge_faces[e] = (1u << (2 * u + bu)) | (1u << (2 * v + bv));
        edge_of[edge_lower[e]][edge_upper[e]] = edge_of[edge_upper[e]][edge_lower[e]] = e;
      }
    }
    for (int a = 0; a < 3; ++a) {
      const int u = (a + 1) % 3, v = (a + 2) % 3;
      for (int s = 0; s < 2; ++s) {
        // (u, v) = (0,0) (1,0) (1,1) (0,1) is counter-clockwise seen from +a (e_u x e_v = e_a).
        const int uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
        std::array<int, 4> q{};
        for (int t = 0; t < 4; ++t) {
          const int src = s == 1 ? t : (4 - t) % 4;  // side 0 looks from -a: reversed order
          q[t] = (s << a) | (uv[src][0] << u) | (uv[src][1] << v);
        }
        face_corners[2 * a + s] = q;
        for (int t = 0; t < 4; ++t) face_edges[2 * a + s][t] = edge_of[q[t]][q[(t + 1) % 4]];
      }
    }
  }
};

const CubeTables& tables() {
  static const CubeTables t;
  return t;
}

/** A reference to a mesh vertex inside a chunk: an edge id (3 corner + axis) when >= 0, else
 *  -(1 + index) of a centre vertex of the chunk. */
using Ref = std::int64_t;

struct Chunk {
  std::vector<Ref> triangles;  // three refs per triangle
  std::vector<Eigen::Vector3d> centres;
  std::size_t skipped = 0;
  bool keyed = false;            // fill the two below (a region's run)
  std::vector<Key> triangle_cell;  // per triangle: its cell
  std::vector<Key> centre_cell;    // per centre: its cell
};

/** The need of a region's halo check at x (0 without a region). */
double needAt(const MarchingCubesRegion* region, const Eigen::Vector3d& x, double reach) {
  return region && region->need ? region->need(x, reach) : 0.0;
}

/** The lattice of the band: corner (i, j, k) at lo + cell (i - B, j - B, k - B), so that
 *  dilated indices stay >= 0. */
struct Lattice {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  double cell = 0.0;
  int band = 0;  ///< cells of dilation (the option plus the iso-level offset)
  int B = 0;     ///< band + 1
  int side = 0;  ///< 2 band + 1
  std::size_t finite = 0;  ///< finite anchors

  Eigen::Vector3d cornerPosition(Key key) const {
    const Eigen::Array3i c = decode(key);
    return Eigen::Vector3d(lo.x() + cell * (c.x() - B), lo.y() + cell * (c.y() - B), lo.z() + cell * (c.z() - B));
  }
};

/** Validates the options and anchors and sets up the lattice (messages in the order users see). */
Lattice checkedLattice(const PointSetSurface& surface, const std::vector<Eigen::Vector3d>& anchors,
                       const MarchingCubesOptions& o, const MarchingCubesRegion* region) {
  const char* fn = "meshPointSetSurface";
  if (!(o.cell_size > 0.0) || !std::isfinite(o.cell_size))
    throw InvalidInputError(std::string(fn) + ": cell_size = " + std::to_string(o.cell_size) + " must be positive");
  if (o.band < 0 || o.band > 8)
    throw InvalidInputError(std::string(fn) + ": band = " + std::to_string(o.band) + " must be in [0, 8]");
  if (!std::isfinite(o.iso_level))
    throw InvalidInputError(std::string(fn) + ": iso_level must be finite");
  if (o.project_vertices && o.iso_level != 0.0)
    throw InvalidInputError(std::string(fn) + ": project_vertices needs iso_level 0, got " +
                            std::to_string(o.iso_level) + " (the projection goes to f = 0)");
  if (o.project_vertices && (!(o.projection.tolerance > 0.0) || o.projection.max_iterations < 1))
    throw InvalidInputError(std::string(fn) + ": projection tolerance must be positive and max_iterations >= 1");
  if (surface.normalMethod() == NormalMethod::Covariance)
    throw InvalidInputError(std::string(fn) +
                            ": the covariance normal variant has no consistent sign; marching cubes needs oriented "
                            "normals (OrientedAverage, or InputNormals with oriented input normals)");
  Lattice lat;
  const double cell = o.cell_size;
  lat.cell = cell;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
  Eigen::Vector3d hi = -lo;
  std::size_t finite = 0;
  for (const auto& p : anchors)
    if (p.allFinite()) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      ++finite;
    }
  if (finite == 0) throw InvalidInputError(std::string(fn) + ": no finite anchor point");
  // A part of a larger run: that run's lattice and its checks.
  std::size_t checked = finite;
  if (region) {
    lo = region->lo;
    hi = region->hi;
    checked = region->finite;
  }
  // The iso surface lies |iso_level| off the zero set: widen the band by as many cells.
  const double iso_cells = std::ceil(std::abs(o.iso_level) / cell);
  if (!(iso_cells <= 64.0))
    throw InvalidInputError(std::string(fn) + ": iso_level = " + std::to_string(o.iso_level) + " is " +
                            std::to_string(iso_cells) + " cells off the samples; at most 64 are supported");
  const int band = o.band + static_cast<int>(iso_cells);
  const int B = band + 1;
  const double extent = ((hi - lo) / cell).maxCoeff() + 2.0 * B + 2.0;
  if (!(extent < double(1 << 20)))
    throw InvalidInputError(std::string(fn) + ": cell_size = " + std::to_string(cell) + " gives " +
                            std::to_string(extent) + " cells along an axis; at most 2^20 are supported");
  const int side = 2 * band + 1;
  if (double(checked) * side * side * side > double(o.max_cells))
    throw InvalidInputError(std::string(fn) + ": the band may hold " + std::to_string(checked * side * side * side) +
                            " cells, more than max_cells = " + std::to_string(o.max_cells));
  lat.lo = lo;
  lat.band = band;
  lat.B = B;
  lat.side = side;
  lat.finite = finite;
  return lat;
}

/** Cells holding an anchor, dilated by the band (those \a owns accepts, when given): sorted,
 *  unique Morton keys. */
std::vector<Key> bandCells(const std::vector<Eigen::Vector3d>& anchors, const Lattice& lat, int threads,
                           const MarchingCubesRegion* region) {
  const Eigen::Vector3d& lo = lat.lo;
  const double cell = lat.cell;
  const int band = lat.band, B = lat.B, side = lat.side;
  const std::size_t finite = lat.finite;
  std::vector<Key> occupied;
  occupied.reserve(finite);
  for (const auto& p : anchors)
    if (p.allFinite()) {
      const Eigen::Vector3d g = (p - lo) / cell;
      occupied.push_back(encode(std::int64_t(std::floor(g.x())) + B, std::int64_t(std::floor(g.y())) + B,
                                std::int64_t(std::floor(g.z())) + B));
    }
  // The sorts on the options' threads (by default they take all cores: costly per tile).
  __gnu_parallel::sort(occupied.begin(), occupied.end(), __gnu_parallel::default_parallel_tag(threads));
  occupied.erase(std::unique(occupied.begin(), occupied.end()), occupied.end());
  const std::function<bool(const Eigen::Vector3d&)> owns = region ? region->owns : nullptr;
  if (owns) {
    // A region's: drop the anchor cells whose dilation has no centre in its bound.
    std::size_t w = 0;
    for (Key key : occupied) {
      const Eigen::Vector3d c = lat.cornerPosition(key);
      const double reach = (band + 0.5) * cell;
      bool near = true;
      for (int d = 0; d < 2; ++d)
        near = near && c[d] + 0.5 * cell + reach >= region->owned_lo[d] && c[d] + 0.5 * cell - reach <= region->owned_hi[d];
      if (near) occupied[w++] = key;
    }
    occupied.resize(w);
  }
  std::vector<Key> cells(occupied.size() * side * side * side);
  {
    const std::int64_t m = static_cast<std::int64_t>(occupied.size());
#pragma omp parallel for schedule(static) num_threads(threads)
    for (std::int64_t t = 0; t < m; ++t) {
      const Eigen::Array3i c = decode(occupied[t]);
      std::size_t w = static_cast<std::size_t>(t) * side * side * side;
      for (int dz = -band; dz <= band; ++dz)
        for (int dy = -band; dy <= band; ++dy)
          for (int dx = -band; dx <= band; ++dx) cells[w++] = encode(c.x() + dx, c.y() + dy, c.z() + dz);
    }
  }
  if (owns) {
    // A region's cells only (by their centre), dropped before the sort.
    const Key none = ~Key(0);
    const std::int64_t m = static_cast<std::int64_t>(cells.size());
#pragma omp parallel for schedule(static) num_threads(threads)
    for (std::int64_t t = 0; t < m; ++t)
      if (!owns(lat.cornerPosition(cells[t]) + Eigen::Vector3d::Constant(0.5 * lat.cell))) cells[t] = none;
    cells.erase(std::remove(cells.begin(), cells.end(), none), cells.end());
  }
  __gnu_parallel::sort(cells.begin(), cells.end(), __gnu_parallel::default_parallel_tag(threads));
  cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
  return cells;
}



/** Corners of the cells, each once: sorted, unique keys. */
std::vector<Key> cellCorners(const std::vector<Key>& cells, int threads) {
  std::vector<Key> corners(cells.size() * 8);
  {
    const std::int64_t m = static_cast<std::int64_t>(cells.size());
#pragma omp parallel for schedule(static) num_threads(threads)
    for (std::int64_t t = 0; t < m; ++t) {
      const Eigen::Array3i c = decode(cells[t]);
      for (int q = 0; q < 8; ++q) corners[8 * t + q] = encode(c.x() + (q & 1), c.y() + ((q >> 1) & 1), c.z() + (q >> 2));
    }
  }
  __gnu_parallel::sort(corners.begin(), corners.end(), __gnu_parallel::default_parallel_tag(threads));
  corners.erase(std::unique(corners.begin(), corners.end()), corners.end());
  return corners;
}

/** g - iso at every corner, NaN when invalid (math.md section 11). */
std::vector<double> cornerValues(const PointSetSurface& surface, const std::vector<Key>& corners, const Lattice& lat,
                                 const MarchingCubesOptions& o, int threads, MarchingCubesRegion* region) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> value(corners.size(), nan);  // g - iso, NaN when invalid
  // Eq. 8.10 is a condition on surface points, where f = 0. A corner sits up to sqrt(3) cells
  // off the surface, and ||c'|| grows with that normal offset too (c' = (x - c) / h for a
  // global h), which would cut holes into a closed surface. So a corner that fails the limit
  // is judged by its foot on its local plane, x + f(x) n(x): on the surface both agree, near a
  // boundary the foot fails as well. One more evaluation, for those corners only.
  std::vector<double> need(region ? corners.size() : 0, 0.0);
  auto cornerValue = [&](const Eigen::Vector3d& x, std::int64_t t) {
    const SurfaceEvaluation e = surface.evaluate(x);
    if (region) need[t] = needAt(region, x, 0.0);
    if (!e.defined() || !std::isfinite(e.value)) return nan;
    if (e.status == PointStatus::OffCenter) {
      const Eigen::Vector3d foot = x + e.value * e.normal;
      if (region) need[t] = std::max(need[t], needAt(region, foot, 0.0));
      if (!surface.evaluate(foot).ok()) return nan;
    }
    return -e.value - o.iso_level;
  };
  {
    const std::int64_t m = static_cast<std::int64_t>(corners.size());
#pragma omp parallel for schedule(dynamic, 512) num_threads(threads)
    for (std::int64_t t = 0; t < m; ++t) {
      value[t] = cornerValue(lat.cornerPosition(corners[t]), t);
    }
  }
  for (double v : need) region->needed = std::max(region->needed, v);
  return value;
}

/** The evaluated corners: lookup by key and the vertex on a grid edge. */
struct CornerField {
  const std::vector<Key>& corners;
  const std::vector<double>& value;
  const Lattice& lat;

  std::int64_t cornerIndex(Key key) const {
    const auto it = std::lower_bound(corners.begin(), corners.end(), key);
    return (it != corners.end() && *it == key) ? std::int64_t(it - corners.begin()) : -1;
  }
  Eigen::Vector3d edgeVertex(std::int64_t lower, std::int64_t upper, int axis) const {
    const double ga = value[lower], gb = value[upper];
    const double t = ga / (ga - gb);
    Eigen::Vector3d x = lat.cornerPosition(corners[lower]);
    x[axis] += t * lat.cell;
    return x;
  }
};

/** Segments on the faces of one cell with corner values \a g: next[e] is the edge where the
 *  segment that enters the cell's surface at edge e leaves it (-1: no segment). */
void faceSegments(const std::array<double, 8>& g, std::array<int, 12>& next) {
  const CubeTables& T = tables();
  // Segments on the faces, from the crossing where the corners go from outside (g >= iso)
  // to inside to the crossing where they go back (counter-clockwise seen from outside):
  // inside is then on the right of every segment, and the loops they close into run
  // counter-clockwise around the outward normal.
  next.fill(-1);
  for (int f = 0; f < 6; ++f) {
    const auto& q = T.face_corners[f];
    const auto& fe = T.face_edges[f];
    int in[2], out_[2], nin = 0, nout = 0;  // crossings going inside / outside, in face order
    int in_pos[2] = {0, 0};
    for (int m = 0; m < 4; ++m) {
      const bool a = g[q[m]] < 0.0, b = g[q[(m + 1) % 4]] < 0.0;
      if (a == b) continue;
      if (!a) {
        in_pos[nin] = m;
        in[nin++] = fe[m];
      } else {
        out_[nout++] = fe[m];
      }
    }
    if (nin == 1) {
      next[in[0]] = out_[0];
    } else if (nin == 2) {
      // Four crossings. Asymptotic decider: the bilinear interpolant's saddle value,
      // (g0 g2 - g1 g3) / (g0 + g2 - g1 - g3), is invariant under the rotations and the
      // reflection of the corner order, so both cells of the face decide alike.
      const double g0 = g[q[0]], g1 = g[q[1]], g2 = g[q[2]], g3 = g[q[3]];
      const double num = g0 * g2 - g1 * g3, den = (g0 + g2) - (g1 + g3);
      const bool joined = (num > 0.0 && den < 0.0) || (num < 0.0 && den > 0.0);  // saddle inside
      for (int r = 0; r < 2; ++r) {
        const int m = in_pos[r];
        // separated insides: the inward crossing on edge m pairs with the outward one on
        // edge m + 1 (cutting off corner m + 1); joined: with the one on edge m - 1.
        const int partner = joined ? (m + 3) % 4 : (m + 1) % 4;
        next[fe[m]] = fe[partner];
      }
    }
  }
}

/** Closes the face segments \a next of a cell into loops and triangulates them into \a out. */
void triangulateLoops(const std::array<int, 12>& next, const std::array<std::int64_t, 8>& idx,
                      const CornerField& field, Key cell, Chunk& out) {
  const std::size_t first = out.triangles.size();
  const CubeTables& T = tables();
  auto position = [&](int e) {
    return field.edgeVertex(idx[T.edge_lower[e]], idx[T.edge_upper[e]], T.edge_axis[e]);
  };
  auto ref = [&](int e) { return Ref(idx[T.edge_lower[e]] * 3 + T.edge_axis[e]); };
  std::array<bool, 12> used{};
  for (int e0 = 0; e0 < 12; ++e0) {
    if (next[e0] < 0 || used[e0]) continue;
    int loop[12], k = 0;
    for (int e = e0; e >= 0 && !used[e] && k < 12; e = next[e]) {
      used[e] = true;
      loop[k++] = e;
    }
    if (k < 3) continue;  // cannot happen for consistent face segments
    if (k == 3) {
      for (int i = 0; i < 3; ++i) out.triangles.push_back(ref(loop[i]));
      continue;
    }
    // A fan diagonal must not lie in a cube face (the neighbour cell could produce it too).
    auto diagonalOk = [&](int a) {
      for (int j = 0; j < k; ++j) {
        if (j == a || j == (a + 1) % k || j == (a + k - 1) % k) continue;
        if (T.edge_faces[loop[a]] & T.edge_faces[loop[j]]) return false;
      }
      return true;
    };
    int apex = -1;
    if (k == 4) {
      const bool ok0 = diagonalOk(0), ok1 = diagonalOk(1);
      if (ok0 && ok1)
        apex = (position(loop[0]) - position(loop[2])).squaredNorm() <=
                       (position(loop[1]) - position(loop[3])).squaredNorm()
                   ? 0
                   : 1;
      else
        apex = ok0 ? 0 : ok1 ? 1 : -1;
    } else {
      for (int a = 0; a < k && apex < 0; ++a)
        if (diagonalOk(a)) apex = a;
    }
    if (apex >= 0) {
      for (int i = 1; i + 1 < k; ++i) {
        out.triangles.push_back(ref(loop[apex]));
        out.triangles.push_back(ref(loop[(apex + i) % k]));
        out.triangles.push_back(ref(loop[(apex + i + 1) % k]));
      }
    } else {
      Eigen::Vector3d centre = Eigen::Vector3d::Zero();
      for (int i = 0; i < k; ++i) centre += position(loop[i]);
      out.centres.push_back(centre / k);
      if (out.keyed) out.centre_cell.push_back(cell);
      const Ref cref = -static_cast<Ref>(out.centres.size());
      for (int i = 0; i < k; ++i) {
        out.triangles.push_back(cref);
        out.triangles.push_back(ref(loop[i]));
        out.triangles.push_back(ref(loop[(i + 1) % k]));
      }
    }
  }
  if (out.keyed) out.triangle_cell.resize(out.triangle_cell.size() + (out.triangles.size() - first) / 3, cell);
}

/** The triangles of every cell, in a fixed number of contiguous chunks concatenated in order:
 *  the same mesh for any thread count. */
std::vector<Chunk> triangulateCells(const std::vector<Key>& cells, const CornerField& field, int threads, bool keyed) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double>& value = field.value;
  const std::int64_t ncell = static_cast<std::int64_t>(cells.size());
  const std::int64_t nchunk = std::max<std::int64_t>(1, std::min<std::int64_t>(1024, ncell / 64));
  std::vector<Chunk> chunks(nchunk);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (std::int64_t ch = 0; ch < nchunk; ++ch) {
    Chunk& out = chunks[ch];
    out.keyed = keyed;
    const std::int64_t begin = ncell * ch / nchunk, end = ncell * (ch + 1) / nchunk;
    for (std::int64_t t = begin; t < end; ++t) {
      const Eigen::Array3i c = decode(cells[t]);
      std::array<std::int64_t, 8> idx{};
      std::array<double, 8> g{};
      bool valid = true;
      int negatives = 0;
      for (int q = 0; q < 8 && valid; ++q) {
        idx[q] = field.cornerIndex(encode(c.x() + (q & 1), c.y() + ((q >> 1) & 1), c.z() + (q >> 2)));
        g[q] = idx[q] >= 0 ? value[idx[q]] : nan;
        valid = !std::isnan(g[q]);
        negatives += g[q] < 0.0;
      }
      if (!valid) {
        ++out.skipped;
        continue;
      }
      if (negatives == 0 || negatives == 8) continue;
      std::array<int, 12> next;
      faceSegments(g, next);
      triangulateLoops(next, idx, field, cells[t], out);
    }
  }
  return chunks;
}

/** Weld: one vertex per grid edge in use, numbered in edge order, then the centre vertices. */
IndexedMesh weld(const std::vector<Chunk>& chunks, const CornerField& field, MarchingCubesStats& stats,
                 int threads, MarchingCubesKeys* keys) {
  const std::vector<Key>& corners = field.corners;
  std::vector<std::int32_t> vertex_of(corners.size() * 3, -1);
  for (const Chunk& ch : chunks) {
    stats.skipped_cells += ch.skipped;
    stats.centre_vertices += ch.centres.size();
    for (Ref r : ch.triangles)
      if (r >= 0) vertex_of[r] = 0;
  }
  IndexedMesh mesh;
  std::vector<Ref> edge_ids;
  for (std::size_t e = 0; e < vertex_of.size(); ++e)
    if (vertex_of[e] == 0) {
      vertex_of[e] = static_cast<std::int32_t>(edge_ids.size());
      edge_ids.push_back(static_cast<Ref>(e));
    }
  const std::size_t nedge = edge_ids.size();
  mesh.vertices.resize(nedge + stats.centre_vertices);
  {
    const std::int64_t m = static_cast<std::int64_t>(nedge);
#pragma omp parallel for schedule(static) num_threads(threads)
    for (std::int64_t t = 0; t < m; ++t) {
      const std::int64_t lower = edge_ids[t] / 3;
      const int axis = static_cast<int>(edge_ids[t] % 3);
      Eigen::Array3i c = decode(corners[lower]);
      c[axis] += 1;
      mesh.vertices[t] = field.edgeVertex(lower, field.cornerIndex(encode(c.x(), c.y(), c.z())), axis);
    }
  }
  std::size_t ntri = 0;
  for (const Chunk& ch : chunks) ntri += ch.triangles.size() / 3;
  mesh.triangles.reserve(ntri);
  std::size_t centre_base = nedge;
  for (const Chunk& ch : chunks) {
    for (std::size_t i = 0; i < ch.centres.size(); ++i) mesh.vertices[centre_base + i] = ch.centres[i];
    auto index = [&](Ref r) {
      return r >= 0 ? vertex_of[r] : static_cast<std::int32_t>(centre_base + static_cast<std::size_t>(-r - 1));
    };
    for (std::size_t i = 0; i < ch.triangles.size(); i += 3)
      mesh.triangles.emplace_back(index(ch.triangles[i]), index(ch.triangles[i + 1]), index(ch.triangles[i + 2]));
    centre_base += ch.centres.size();
  }
  if (keys) {
    // Edge vertices: their lower corner and axis; centres: their cell and rank in it.
    keys->key.resize(mesh.vertices.size());
    keys->sub.resize(mesh.vertices.size());
    for (std::size_t t = 0; t < nedge; ++t) {
      keys->key[t] = corners[static_cast<std::size_t>(edge_ids[t] / 3)];
      keys->sub[t] = static_cast<std::uint32_t>(edge_ids[t] % 3);
    }
    std::size_t v = nedge;
    Key previous = 0;
    std::uint32_t rank = 0;
    keys->triangle_cell.clear();
    keys->triangle_cell.reserve(ntri);
    for (const Chunk& ch : chunks) {
      for (Key cell : ch.centre_cell) {
        rank = (v > nedge && cell == previous) ? rank + 1 : 0;
        previous = cell;
        keys->key[v] = cell;
        keys->sub[v++] = 3 + rank;
      }
      keys->triangle_cell.insert(keys->triangle_cell.end(), ch.triangle_cell.begin(), ch.triangle_cell.end());
    }
  }
  return mesh;
}

/** Exact normals, or the projection (which gives them too), per vertex. */
void vertexNormals(const PointSetSurface& surface, const MarchingCubesOptions& o, IndexedMesh& mesh,
                   MarchingCubesStats& stats, int threads, MarchingCubesRegion* region) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  mesh.normals.assign(mesh.vertices.size(), Eigen::Vector3d::Constant(nan));
  ProjectionOptions popt = o.projection;
  popt.compute_curvature = false;
  popt.compute_normal = true;
  std::vector<unsigned char> failed(mesh.vertices.size(), 0);
  std::vector<double> need(region ? mesh.vertices.size() : 0, 0.0);
  {
    const std::int64_t m = static_cast<std::int64_t>(mesh.vertices.size());
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
    for (std::int64_t t = 0; t < m; ++t) {
      Eigen::Vector3d& x = mesh.vertices[t];
      if (o.project_vertices) {
        const ProjectionResult r = surface.project(x, popt);
        if (region) need[t] = needAt(region, x, std::isfinite(r.reach) ? r.reach : HUGE_VAL);
        if (r.ok() && r.normal.allFinite()) {
          x = r.point;
          mesh.normals[t] = r.normal;  // oriented like n(q): outward
          continue;
        }
        failed[t] = 1;
      }
      const SurfaceEvaluation e = surface.evaluate(x, true);
      if (region) need[t] = std::max(need[t], needAt(region, x, 0.0));
      const double len = e.gradient.norm();
      if (e.defined() && std::isfinite(len) && len > 0.0)
        mesh.normals[t] = -e.gradient / len;
      else if (e.normal.allFinite())
        mesh.normals[t] = e.normal;
    }
  }
  for (unsigned char f : failed) stats.projection_failures += f;
  for (double v : need) region->needed = std::max(region->needed, v);
}

}  // namespace

namespace {

IndexedMesh meshImpl(const PointSetSurface& surface, const std::vector<Eigen::Vector3d>& anchors,
                     const MarchingCubesOptions& o, MarchingCubesStats* stats_out, MarchingCubesRegion* region,
                     MarchingCubesKeys* keys) {
  const Lattice lat = checkedLattice(surface, anchors, o, region);
  const int threads = detail::threadCount(o.threads);
  MarchingCubesStats stats;
  const std::vector<Key> cells = bandCells(anchors, lat, threads, region);
  stats.cells = cells.size();
  const std::vector<Key> corners = cellCorners(cells, threads);
  stats.corners = corners.size();
  const std::vector<double> value = cornerValues(surface, corners, lat, o, threads, region);
  for (double v : value)
    if (std::isnan(v)) ++stats.invalid_corners;
  const CornerField field{corners, value, lat};
  std::vector<Chunk> chunks = triangulateCells(cells, field, threads, keys != nullptr);
  IndexedMesh mesh = weld(chunks, field, stats, threads, keys);
  chunks.clear();
  chunks.shrink_to_fit();
  vertexNormals(surface, o, mesh, stats, threads, region);
  if (stats_out) *stats_out = stats;
  return mesh;
}

}  // namespace

IndexedMesh meshPointSetSurface(const PointSetSurface& surface, const std::vector<Eigen::Vector3d>& anchors,
                                const MarchingCubesOptions& o, MarchingCubesStats* stats_out) {
  return meshImpl(surface, anchors, o, stats_out, nullptr, nullptr);
}

IndexedMesh meshPointSetSurfaceRegion(const PointSetSurface& surface, const std::vector<Eigen::Vector3d>& anchors,
                                      const MarchingCubesOptions& o, MarchingCubesRegion& region,
                                      MarchingCubesKeys& keys, MarchingCubesStats* stats_out) {
  region.needed = 0.0;
  return meshImpl(surface, anchors, o, stats_out, &region, &keys);
}

}  // namespace pss
