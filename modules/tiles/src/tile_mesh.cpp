// Tiled marching cubes: one tile's cells of the whole grid, and the welded merge (tile_mesh.h).
#include <pss/tiles/tile_mesh.h>

#include <pss/common/exceptions.h>

#include "tile_samples.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <tuple>

namespace pss {
namespace tiles {

TileMesh meshTile(const std::vector<TilePoint>& points, const TileGrid& grid, int tile, double halo,
                  const TileMeshSettings& settings, const CloudSummary& summary) {
  TileMesh out;
  const std::size_t n = points.size();
  if (n == 0) return out;
  // The samples as pss::setupSupports and pss::samplesFromCloud give them (see projectTile).
  const SurfaceSamples samples = internal::samplesOfTile(points, settings.normals, settings.radius);
  const PointSetSurface surface(samples, settings.surface);
  const bool everything = grid.coversAll(tile, halo, summary.lo, summary.hi);
  const double cell = settings.mesh.cell_size;
  const double slack = kHaloSafety * std::max(cell, grid.size);
  MarchingCubesRegion region;
  region.lo = summary.lo;
  region.hi = summary.hi;
  region.finite = static_cast<std::size_t>(summary.finite);
  region.owns = [&](const Eigen::Vector3d& c) { return grid.tileOf(c.x(), c.y()) == tile; };
  {
    // The column, a cell wider (rounding); unbounded past the grid's border tiles (tileOf clamps).
    double xlo, xhi, ylo, yhi;
    grid.cell(tile, xlo, xhi, ylo, yhi);
    const int i = tile % grid.nx, j = tile / grid.nx;
    region.owned_lo = Eigen::Vector2d(i == 0 ? -HUGE_VAL : xlo - cell, j == 0 ? -HUGE_VAL : ylo - cell);
    region.owned_hi = Eigen::Vector2d(i == grid.nx - 1 ? HUGE_VAL : xhi + cell, j == grid.ny - 1 ? HUGE_VAL : yhi + cell);
  }
  if (!everything)
    region.need = [&](const Eigen::Vector3d& x, double reach) {
      return grid.haloFor(tile, x.x(), x.y(), reach * (1.0 + kHaloSafety) + slack);
    };
  out.mesh = meshPointSetSurfaceRegion(surface, samples.positions, settings.mesh, region, out.keys, &out.stats);
  out.needed_halo = region.needed;
  if (!everything && out.stats.cells > 0) {
    // The band of the owned cells: every sample whose cell lies within `band` cells of one,
    // i.e. within (band + 1/2) cells of its centre, inside (band + 1) cells of the column.
    const double iso_cells = std::ceil(std::abs(settings.mesh.iso_level) / cell);
    const double band = settings.mesh.band + iso_cells;
    out.needed_halo = std::max(out.needed_halo, (band + 1.0) * cell * (1.0 + kHaloSafety) + slack);
  }
  return out;
}

TileMeshPart partOf(const TileMesh& t) {
  TileMeshPart p;
  p.key = t.keys.key;
  p.sub = t.keys.sub;
  p.triangle_cell = t.keys.triangle_cell;
  const std::size_t nv = t.mesh.vertices.size();
  p.xyz.resize(6 * nv);
  for (std::size_t v = 0; v < nv; ++v)
    for (int d = 0; d < 3; ++d) {
      p.xyz[6 * v + d] = static_cast<float>(t.mesh.vertices[v][d]);
      p.xyz[6 * v + 3 + d] = static_cast<float>(t.mesh.normals[v][d]);
    }
  p.triangles.resize(3 * t.mesh.triangles.size());
  for (std::size_t f = 0; f < t.mesh.triangles.size(); ++f)
    for (int c = 0; c < 3; ++c) p.triangles[3 * f + c] = t.mesh.triangles[f][c];
  return p;
}

void mergeTileMeshes(const std::vector<TileMeshPart>& parts, std::vector<float>& xyz,
                     std::vector<std::int32_t>& triangles) {
  const char* fn = "pss::tiles::mergeTileMeshes";
  struct V {
    std::uint32_t centre;  // 0: on a grid edge, 1: a centre vertex (numbered after all edge ones)
    std::uint64_t key;
    std::uint32_t sub, part, index;
    bool operator<(const V& o) const {
      return std::tie(centre, key, sub, part, index) < std::tie(o.centre, o.key, o.sub, o.part, o.index);
    }
  };
  std::vector<V> all;
  std::size_t nt = 0;
  for (std::size_t q = 0; q < parts.size(); ++q) {
    const TileMeshPart& p = parts[q];
    if (p.key.size() != p.sub.size() || p.xyz.size() != 6 * p.key.size() || p.triangles.size() != 3 * p.triangle_cell.size())
      throw InvalidInputError(std::string(fn) + ": part " + std::to_string(q) + " is inconsistent");
    for (std::size_t v = 0; v < p.key.size(); ++v)
      all.push_back({p.sub[v] >= 3 ? 1u : 0u, p.key[v], p.sub[v], static_cast<std::uint32_t>(q), static_cast<std::uint32_t>(v)});
    nt += p.triangle_cell.size();
  }
  std::sort(all.begin(), all.end());
  std::vector<std::vector<std::int32_t>> index(parts.size());
  for (std::size_t q = 0; q < parts.size(); ++q) index[q].assign(parts[q].key.size(), -1);
  xyz.clear();
  std::int32_t next = -1;
  for (std::size_t a = 0; a < all.size(); ++a) {
    const V& v = all[a];
    const float* src = &parts[v.part].xyz[6 * v.index];
    if (a > 0 && all[a - 1].centre == v.centre && all[a - 1].key == v.key && all[a - 1].sub == v.sub) {
      // The same vertex from another tile (a seam): it must be the same bit for bit.
      if (v.centre) throw InvalidInputError(std::string(fn) + ": a cell's centre vertex is in two parts");
      if (std::memcmp(src, &xyz[6 * next], 6 * sizeof(float)) != 0)
        throw InvalidInputError(std::string(fn) + ": a seam vertex differs between two tiles (not exact)");
    } else {
      ++next;
      xyz.insert(xyz.end(), src, src + 6);
    }
    index[v.part][v.index] = next;
  }
  struct T {
    std::uint64_t cell;
    std::uint32_t part, index;
    bool operator<(const T& o) const { return std::tie(cell, part, index) < std::tie(o.cell, o.part, o.index); }
  };
  std::vector<T> tri;
  tri.reserve(nt);
  for (std::size_t q = 0; q < parts.size(); ++q)
    for (std::size_t f = 0; f < parts[q].triangle_cell.size(); ++f)
      tri.push_back({parts[q].triangle_cell[f], static_cast<std::uint32_t>(q), static_cast<std::uint32_t>(f)});
  std::sort(tri.begin(), tri.end());
  triangles.clear();
  triangles.reserve(3 * nt);
  for (std::size_t a = 0; a < tri.size(); ++a) {
    if (a > 0 && tri[a - 1].cell == tri[a].cell && tri[a - 1].part != tri[a].part)
      throw InvalidInputError(std::string(fn) + ": a cell is meshed by two parts");
    const TileMeshPart& p = parts[tri[a].part];
    for (int c = 0; c < 3; ++c) {
      const std::int32_t local = p.triangles[3 * tri[a].index + c];
      if (local < 0 || static_cast<std::size_t>(local) >= p.key.size())
        throw InvalidInputError(std::string(fn) + ": a triangle indexes no vertex of its part");
      triangles.push_back(index[tri[a].part][local]);
    }
  }
}

}  // namespace tiles
}  // namespace pss
