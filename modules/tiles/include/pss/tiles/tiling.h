#pragma once
/** \file tiling.h
 *  \brief Out-of-core tiling of a point cloud (issue 16): the cloud is cut into columns
 *  (tiles) of a square grid in x and y, each stored on disk with its interior (the points it
 *  owns) and a halo (the points around it that the interior's results depend on), so that
 *  every tile can be processed alone, anywhere, and each interior result equals that of the
 *  whole cloud bit for bit (tile_projection.h).
 *
 *  \code
 *  pss::io::CloudChunkReader reader("scan.pcd");
 *  const pss::tiles::CloudSummary summary = pss::tiles::summarizeCloud(reader, 1 << 16);
 *  const pss::tiles::TileGrid grid = pss::tiles::TileGrid::cover(summary.lo, summary.hi, 50.0);
 *  pss::tiles::TemporaryDirectory dir("out_dir");               // removed again when destroyed
 *  std::vector<pss::tiles::TileRequest> all;                    // every tile, halo 3 m
 *  for (int t = 0; t < grid.count(); ++t) all.push_back({t, 3.0});
 *  pss::tiles::BucketOptions options;
 *  options.owner_path = dir.path() + "/owners.bin";
 *  const pss::tiles::BucketResult r = pss::tiles::bucketPoints(reader, grid, all, dir.path(), options);
 *  std::vector<pss::tiles::TilePoint> tile = pss::tiles::readTile(dir.path(), 0);
 *  \endcode
 *  Memory: one chunk of the input and a small write buffer per tile; never the whole cloud. */
#include <pss/io/cloud_reader.h>

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace pss {
namespace tiles {

/** \brief One point of a tile file. */
struct TilePoint {
  std::uint64_t index = 0;  ///< position in the input (row-major)
  float x = 0.f, y = 0.f, z = 0.f;
  float nx = 0.f, ny = 0.f, nz = 0.f;  ///< the input's normal (NaN when the input has none)
  double radius = 0.0;  ///< per-point support radius when the bucketing was given radii, else 0
  std::uint32_t interior = 0;  ///< 1: the tile owns this point (it is in the tile's interior)
};

/** \brief Marks a point that no tile owns: its coordinates are not finite. */
constexpr std::uint32_t kNoTile = 0xffffffffu;

/** \brief A square grid of columns in x and y. Tile (i, j) owns the points with
 *  floor((x - x0) / size) = i and floor((y - y0) / size) = j (clamped to the grid), and loads
 *  those whose x and y lie within its halo of its cell [x0 + i size, x0 + (i + 1) size] x
 *  [y0 + j size, y0 + (j + 1) size]. Columns are unbounded in z. */
struct TileGrid {
  double x0 = 0.0, y0 = 0.0;  ///< lower corner (the cloud's smallest x and y)
  double size = 1.0;          ///< edge of a tile, > 0
  int nx = 1, ny = 1;         ///< tiles along x and y

  /** \brief The grid of edge \a size over the bounding box lo..hi (x and y).
   *  \throws InvalidInputError on a non-positive or non-finite size or more than 2^24 tiles */
  static TileGrid cover(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double size);
  /** \brief nx x ny. */
  int count() const { return nx * ny; }
  /** \brief The tile owning a point at x, y (finite). */
  int tileOf(double x, double y) const;
  /** \brief The cell of tile \a t: [xlo, xhi] x [ylo, yhi]. */
  void cell(int t, double& xlo, double& xhi, double& ylo, double& yhi) const;
  /** \brief Whether a point at x, y lies within \a halo of the cell of tile \a t (is loaded
   *  by a tile of that halo). */
  bool loads(int t, double halo, double x, double y) const;
  /** \brief The smallest halo of tile \a t that loads every point within \a distance of
   *  (x, y) in x and y (0 when the cell itself does). */
  double haloFor(int t, double x, double y, double distance) const;
  /** \brief Whether a tile of halo \a halo loads the whole box lo..hi (x and y). */
  bool coversAll(int t, double halo, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) const;
};

/** \brief What one streaming pass learns about a cloud. */
struct CloudSummary {
  std::uint64_t points = 0;  ///< all points
  std::uint64_t finite = 0;  ///< points with finite x, y, z
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();  ///< smallest finite coordinates (double of the float)
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();  ///< largest finite coordinates
  Eigen::Vector3d first = Eigen::Vector3d::Zero();  ///< the first finite point
  bool normal_fields = false;  ///< the file has normal_x normal_y normal_z
  /** Every finite point has a finite, non-zero normal: the samples then carry normals (as
   *  pss::samplesFromCloud decides for the whole cloud). */
  bool all_normals = false;
  /** Sums of d = p - first over the finite points: sum d and sum d d^T (the spread check). */
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_outer = Eigen::Matrix3d::Zero();  ///< see sum
};

/** \brief One pass over \a reader (rewound first and after) in chunks of \a chunk points.
 *  \throws IOError on a read error */
CloudSummary summarizeCloud(pss::io::CloudChunkReader& reader, std::size_t chunk);

/** \brief A tile to write and its halo. */
struct TileRequest {
  int tile = 0;       ///< tile index in the grid
  double halo = 0.0;  ///< halo width, >= 0
};

/** \brief How bucketPoints reads and writes. */
struct BucketOptions {
  std::size_t chunk = 1 << 16;  ///< points per read (a chunk and its conversions stay in the caches)
  bool normals = false;         ///< store the input's normals (else NaN)
  /** When not empty: a file of one double per input point (in input order), stored as each
   *  point's TilePoint::radius. */
  std::string radii_path;
  /** When not empty: written with one std::uint32_t per input point, its owner tile (kNoTile
   *  for a non-finite point). */
  std::string owner_path;
  /** Halos of supports: a tile of halo h loads a point whose support (its radius + \a margin)
   *  reaches within h of the tile's cell, i.e. within h + radius + margin (x and y), instead of
   *  a point within h. Then every sample whose support contains a point within h of the cell
   *  is loaded, however large its radius (tile_processing.h). */
  bool support_halo = false;
  double radius = 0.0;  ///< with support_halo: > 0 one global radius, else each point's (radii_path)
  double margin = 0.0;  ///< with support_halo: PointSetSurface::neighborhoodMargin() of the whole cloud
  /** The input points [begin, end) only (end is clamped to the input's size): one range of a
   *  tiling cut over several processes, each writing its own piece files. A begin above 0
   *  needs a seekable() reader. radii_path is read and owner_path written for this range
   *  only. */
  std::uint64_t begin = 0;
  std::uint64_t end = ~std::uint64_t(0);  ///< see begin
  /** -1: the tile files are tilePath(dir, tile); >= 0: the piece files tilePath(dir, tile,
   *  piece), which readTile(dir, tile, pieces) puts together in piece order. */
  int piece = -1;
};

/** \brief What bucketPoints wrote. */
struct BucketResult {
  std::vector<std::uint64_t> interior;  ///< per request: points owned
  std::vector<std::uint64_t> loaded;    ///< per request: points written (interior and halo)
};

/** \brief The file of tile \a tile in \a dir; with \a piece >= 0, the file of its piece
 *  \a piece (BucketOptions::piece). */
std::string tilePath(const std::string& dir, int tile, int piece = -1);

/** \brief One pass over \a reader (rewound first): writes, for every request, the tile file
 *  tilePath(dir, tile) with the finite points its halo loads, in input order, marking those
 *  it owns. A point is owned by exactly one tile; tiles not requested are not written.
 *  \throws IOError when a file cannot be written or read */
BucketResult bucketPoints(pss::io::CloudChunkReader& reader, const TileGrid& grid,
                          const std::vector<TileRequest>& requests, const std::string& dir,
                          const BucketOptions& options);

/** \brief The points of a tile file, in input order; with \a pieces > 0, those of its piece
 *  files 0 .. pieces - 1 one after the other (for pieces cut from consecutive input ranges,
 *  also in input order).
 *  \throws IOError when it cannot be read */
std::vector<TilePoint> readTile(const std::string& dir, int tile, int pieces = 0);

/** \brief A new directory (a unique name in \a parent) removed with its contents when this
 *  object is destroyed, also when an exception unwinds. */
class TemporaryDirectory {
public:
  /** \throws IOError when it cannot be created */
  explicit TemporaryDirectory(const std::string& parent, const std::string& prefix = ".pss_tiles.");
  ~TemporaryDirectory();
  TemporaryDirectory(const TemporaryDirectory&) = delete;
  TemporaryDirectory& operator=(const TemporaryDirectory&) = delete;
  /** \brief Its path. */
  const std::string& path() const { return path_; }
  /** \brief Keeps it (and its files) when destroyed. */
  void keep() { keep_ = true; }

private:
  std::string path_;
  bool keep_ = false;
};

}  // namespace tiles
}  // namespace pss
