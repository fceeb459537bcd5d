// The streaming tiler (tiling.h): one pass per set of tiles over the input, in chunks.
#include <pss/tiles/tiling.h>

#include <pss/common/exceptions.h>
#include <pss/io/cloud_io.h>

#include <pcl/point_types.h>

#include <stdlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>

namespace pss {
namespace tiles {
namespace {

namespace fs = std::filesystem;

constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

/** Appends to one file, a buffer at a time (the file is opened per flush: no descriptor is
 *  held per tile). */
struct TileWriter {
  std::string path;
  std::vector<TilePoint> buffer;
  void flush() {
    if (buffer.empty()) return;
    std::FILE* f = std::fopen(path.c_str(), "ab");
    if (!f) throw IOError("pss::tiles::bucketPoints: cannot write '" + path + "': " + std::strerror(errno));
    const std::size_t w = std::fwrite(buffer.data(), sizeof(TilePoint), buffer.size(), f);
    const bool ok = std::fclose(f) == 0 && w == buffer.size();
    if (!ok) throw IOError("pss::tiles::bucketPoints: writing '" + path + "' failed (disk full?)");
    buffer.clear();
  }
};

/** The chunk as points with normals (NaN when the file has none), as fromCloud2 converts them. */
void chunkPoints(const pcl::PCLPointCloud2& chunk, bool normals, const std::string& source,
                 pcl::PointCloud<pcl::PointNormal>& out) {
  if (normals) {
    pss::io::fromCloud2(chunk, out, source);
    return;
  }
  pcl::PointCloud<pcl::PointXYZ> xyz;
  pss::io::fromCloud2(chunk, xyz, source);
  out.resize(xyz.size());
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    pcl::PointNormal& p = out[i];
    p.x = xyz[i].x, p.y = xyz[i].y, p.z = xyz[i].z;
    p.normal_x = p.normal_y = p.normal_z = kNaNf;
  }
}

bool finite(const pcl::PointNormal& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

}  // namespace

TileGrid TileGrid::cover(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double size) {
  if (!(size > 0.0) || !std::isfinite(size))
    throw InvalidInputError("pss::tiles::TileGrid: tile size must be positive and finite");
  TileGrid g;
  g.x0 = lo.x();
  g.y0 = lo.y();
  g.size = size;
  const double nx = std::floor((hi.x() - lo.x()) / size) + 1.0, ny = std::floor((hi.y() - lo.y()) / size) + 1.0;
  if (!(nx * ny <= double(1 << 24)))
    throw InvalidInputError("pss::tiles::TileGrid: tile size " + std::to_string(size) + " gives " +
                            std::to_string(nx * ny) + " tiles (at most 2^24; choose a larger size)");
  g.nx = static_cast<int>(nx);
  g.ny = static_cast<int>(ny);
  return g;
}

int TileGrid::tileOf(double x, double y) const {
  const int i = static_cast<int>(std::min<double>(nx - 1, std::max(0.0, std::floor((x - x0) / size))));
  const int j = static_cast<int>(std::min<double>(ny - 1, std::max(0.0, std::floor((y - y0) / size))));
  return i + nx * j;
}

void TileGrid::cell(int t, double& xlo, double& xhi, double& ylo, double& yhi) const {
  const int i = t % nx, j = t / nx;
  xlo = x0 + size * i;
  xhi = x0 + size * (i + 1);
  ylo = y0 + size * j;
  yhi = y0 + size * (j + 1);
}

bool TileGrid::loads(int t, double halo, double x, double y) const {
  double xlo, xhi, ylo, yhi;
  cell(t, xlo, xhi, ylo, yhi);
  return x >= xlo - halo && x <= xhi + halo && y >= ylo - halo && y <= yhi + halo;
}

double TileGrid::haloFor(int t, double x, double y, double distance) const {
  double xlo, xhi, ylo, yhi;
  cell(t, xlo, xhi, ylo, yhi);
  // Every point within distance of x in x loads iff x - distance >= xlo - halo (and the other sides).
  return std::max({0.0, xlo - (x - distance), (x + distance) - xhi, ylo - (y - distance), (y + distance) - yhi});
}

bool TileGrid::coversAll(int t, double halo, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const {
  double xlo, xhi, ylo, yhi;
  cell(t, xlo, xhi, ylo, yhi);
  return lo.x() >= xlo - halo && hi.x() <= xhi + halo && lo.y() >= ylo - halo && hi.y() <= yhi + halo;
}

CloudSummary summarizeCloud(pss::io::CloudChunkReader& reader, std::size_t chunk) {
  CloudSummary s;
  const auto& fields = reader.layout().fields;
  auto has = [&](const char* n) {
    return std::any_of(fields.begin(), fields.end(), [&](const pcl::PCLPointField& f) { return f.name == n; });
  };
  s.normal_fields = has("normal_x") && has("normal_y") && has("normal_z");
  s.all_normals = s.normal_fields;
  s.points = reader.size();
  s.lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
  s.hi = -s.lo;
  reader.rewind();
  pcl::PCLPointCloud2 blob;
  pcl::PointCloud<pcl::PointNormal> pts;
  while (reader.read(chunk, blob)) {
    chunkPoints(blob, s.normal_fields, "input", pts);
    for (const pcl::PointNormal& p : pts) {
      if (!finite(p)) continue;
      const Eigen::Vector3d v(p.x, p.y, p.z);
      if (s.finite == 0) s.first = v;
      ++s.finite;
      s.lo = s.lo.cwiseMin(v);
      s.hi = s.hi.cwiseMax(v);
      const Eigen::Vector3d d = v - s.first;
      s.sum += d;
      s.sum_outer += d * d.transpose();
      if (s.all_normals) {
        // pss::samplesFromCloud's test of a usable normal.
        const double len = Eigen::Vector3d(p.normal_x, p.normal_y, p.normal_z).norm();
        if (!std::isfinite(len) || !(len > 1e-12)) s.all_normals = false;
      }
    }
  }
  reader.rewind();
  if (s.finite == 0) s.lo = s.hi = Eigen::Vector3d::Zero();
  return s;
}

std::string tilePath(const std::string& dir, int tile, int piece) {
  return dir + "/tile_" + std::to_string(tile) + (piece >= 0 ? "." + std::to_string(piece) : std::string()) + ".bin";
}

BucketResult bucketPoints(pss::io::CloudChunkReader& reader, const TileGrid& grid,
                          const std::vector<TileRequest>& requests, const std::string& dir,
                          const BucketOptions& options) {
  const std::string fn = "pss::tiles::bucketPoints";
  BucketResult result;
  result.interior.assign(requests.size(), 0);
  result.loaded.assign(requests.size(), 0);
  std::vector<int> slot(static_cast<std::size_t>(grid.count()), -1);
  double max_halo = 0.0;
  std::vector<TileWriter> writers(requests.size());
  for (std::size_t r = 0; r < requests.size(); ++r) {
    const TileRequest& q = requests[r];
    if (q.tile < 0 || q.tile >= grid.count() || slot[q.tile] >= 0 || !(q.halo >= 0.0) || !std::isfinite(q.halo))
      throw InvalidInputError(fn + ": bad or repeated tile request " + std::to_string(q.tile));
    slot[q.tile] = static_cast<int>(r);
    max_halo = std::max(max_halo, q.halo);
    writers[r].path = tilePath(dir, q.tile, options.piece);
    std::FILE* f = std::fopen(writers[r].path.c_str(), "wb");  // truncate
    if (!f || std::fclose(f) != 0) throw IOError(fn + ": cannot create '" + writers[r].path + "'");
    writers[r].buffer.reserve(2048);
  }
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> radii(nullptr, &std::fclose), owners(nullptr, &std::fclose);
  if (!options.radii_path.empty()) {
    radii.reset(std::fopen(options.radii_path.c_str(), "rb"));
    if (!radii) throw IOError(fn + ": cannot read '" + options.radii_path + "'");
  }
  if (!options.owner_path.empty()) {
    owners.reset(std::fopen(options.owner_path.c_str(), "wb"));
    if (!owners) throw IOError(fn + ": cannot write '" + options.owner_path + "'");
  }
  const std::uint64_t begin = options.begin, end = std::min<std::uint64_t>(options.end, reader.size());
  if (begin > end) throw InvalidInputError(fn + ": range begins at " + std::to_string(begin) + ", after its end");
  if (begin > 0) {
    reader.seek(begin);
    if (radii && std::fseek(radii.get(), static_cast<long>(begin * sizeof(double)), SEEK_SET) != 0)
      throw IOError(fn + ": '" + options.radii_path + "' is shorter than the input");
  } else {
    reader.rewind();
  }
  pcl::PCLPointCloud2 blob;
  pcl::PointCloud<pcl::PointNormal> pts;
  std::vector<double> r;
  std::vector<std::uint32_t> own;
  // Tiles within max_halo of a cell: the candidates of a point (cells are max_halo / size apart).
  const int reach = static_cast<int>(std::min<double>(std::max(grid.nx, grid.ny), std::ceil(max_halo / grid.size) + 1));
  while (true) {
    const std::uint64_t base = reader.position();
    if (base >= end) break;
    if (!reader.read(static_cast<std::size_t>(std::min<std::uint64_t>(options.chunk, end - base)), blob)) break;
    chunkPoints(blob, options.normals, "input", pts);
    if (radii) {
      r.resize(pts.size());
      if (std::fread(r.data(), sizeof(double), r.size(), radii.get()) != r.size())
        throw IOError(fn + ": '" + options.radii_path + "' is shorter than the input");
    }
    own.assign(pts.size(), kNoTile);
    for (std::size_t k = 0; k < pts.size(); ++k) {
      const pcl::PointNormal& p = pts[k];
      if (!finite(p)) continue;
      const int owner = grid.tileOf(p.x, p.y);
      own[k] = static_cast<std::uint32_t>(owner);
      const int oi = owner % grid.nx, oj = owner / grid.nx;
      TilePoint tp;
      tp.index = base + k;
      tp.x = p.x, tp.y = p.y, tp.z = p.z;
      tp.nx = p.normal_x, tp.ny = p.normal_y, tp.nz = p.normal_z;
      tp.radius = radii ? r[k] : 0.0;
      // The support's reach beyond the halo (with a rounding allowance), and the tiles within it.
      const double extra =
          options.support_halo ? ((options.radius > 0.0 ? options.radius : tp.radius) + options.margin) * (1.0 + 1e-6) : 0.0;
      if (!std::isfinite(extra)) throw InvalidInputError(fn + ": point " + std::to_string(tp.index) + " has no finite radius");
      const int rc = options.support_halo
                         ? static_cast<int>(std::min<double>(std::max(grid.nx, grid.ny), std::ceil((max_halo + extra) / grid.size) + 1))
                         : reach;
      for (int j = std::max(0, oj - rc); j <= std::min(grid.ny - 1, oj + rc); ++j)
        for (int i = std::max(0, oi - rc); i <= std::min(grid.nx - 1, oi + rc); ++i) {
          const int t = i + grid.nx * j;
          const int s = slot[t];
          if (s < 0) continue;
          const bool inside = t == owner;
          if (!inside && !grid.loads(t, requests[s].halo + extra, p.x, p.y)) continue;
          tp.interior = inside ? 1u : 0u;
          writers[s].buffer.push_back(tp);
          ++result.loaded[s];
          if (inside) ++result.interior[s];
          if (writers[s].buffer.size() >= 2048) writers[s].flush();
        }
    }
    if (owners && std::fwrite(own.data(), sizeof(std::uint32_t), own.size(), owners.get()) != own.size())
      throw IOError(fn + ": writing '" + options.owner_path + "' failed (disk full?)");
  }
  for (TileWriter& w : writers) w.flush();
  if (owners && std::fflush(owners.get()) != 0)
    throw IOError(fn + ": writing '" + options.owner_path + "' failed (disk full?)");
  reader.rewind();
  return result;
}

std::vector<TilePoint> readTile(const std::string& dir, int tile, int pieces) {
  std::vector<std::string> paths;
  if (pieces <= 0) paths.push_back(tilePath(dir, tile));
  for (int p = 0; p < pieces; ++p) paths.push_back(tilePath(dir, tile, p));
  std::vector<std::uintmax_t> sizes;
  std::uintmax_t total = 0;
  for (const std::string& path : paths) {
    std::error_code ec;
    const auto bytes = fs::file_size(path, ec);
    if (ec || bytes % sizeof(TilePoint) != 0) throw IOError("pss::tiles::readTile: cannot read '" + path + "'");
    sizes.push_back(bytes / sizeof(TilePoint));
    total += sizes.back();
  }
  std::vector<TilePoint> pts(static_cast<std::size_t>(total));
  std::size_t at = 0;
  for (std::size_t k = 0; k < paths.size(); ++k) {
    if (sizes[k] == 0) continue;
    std::FILE* f = std::fopen(paths[k].c_str(), "rb");
    if (!f) throw IOError("pss::tiles::readTile: cannot read '" + paths[k] + "'");
    const std::size_t got = std::fread(pts.data() + at, sizeof(TilePoint), static_cast<std::size_t>(sizes[k]), f);
    std::fclose(f);
    if (got != sizes[k]) throw IOError("pss::tiles::readTile: '" + paths[k] + "' is truncated");
    at += got;
  }
  return pts;
}

TemporaryDirectory::TemporaryDirectory(const std::string& parent, const std::string& prefix) {
  std::string templ = (parent.empty() ? std::string(".") : parent) + "/" + prefix + "XXXXXX";
  std::vector<char> buf(templ.begin(), templ.end());
  buf.push_back('\0');
  if (!::mkdtemp(buf.data()))
    throw IOError("pss::tiles::TemporaryDirectory: cannot create a directory in '" + parent + "': " + std::strerror(errno));
  path_ = buf.data();
}

TemporaryDirectory::~TemporaryDirectory() {
  if (keep_) return;
  std::error_code ec;
  fs::remove_all(path_, ec);
}

}  // namespace tiles
}  // namespace pss
