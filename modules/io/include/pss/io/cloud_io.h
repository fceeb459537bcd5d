#pragma once
/** \file cloud_io.h
 *  \brief Checked reading and atomic writing of point clouds in PCD and PLY files.
 *
 *  The only place in the library that talks to pcl_io; this header itself needs pcl_common
 *  only. Compared with pcl::io::loadPCDFile / loadPLYFile it adds what a command-line tool
 *  needs to fail cleanly: every problem (missing or unreadable file, unknown extension,
 *  truncated or malformed file, point counts that disagree, a required field that is not
 *  there) throws with one message naming the file and the field, and a written file
 *  appears complete or not at all.
 *
 *  \code
 *  pcl::PCLPointCloud2 blob;
 *  pss::io::loadCloud("scan.ply", blob);
 *  const pss::io::CloudFields fields = pss::io::describeFields(blob);
 *  pcl::PointCloud<pcl::PointNormal> cloud;
 *  pss::io::fromCloud2(blob, cloud, "scan.ply");   // throws if the file has no normals
 *  pss::io::saveCloud("smoothed.pcd", cloud);       // binary PCD, temp file + rename
 *  \endcode
 *
 *  Errors: pss::IOError for problems of the file (missing, unreadable, truncated, malformed,
 *  not writable), pss::InvalidInputError for problems of the request (unknown extension,
 *  a field the point type needs but the file lacks, an empty cloud to write). Both derive
 *  from pcl::PCLException; messages start with the function name. */
#include <pcl/PCLPointCloud2.h>
#include <pcl/point_cloud.h>

#include <Eigen/Geometry>

#include <cstdint>
#include <string>
#include <vector>

namespace pss {
namespace io {

/** \brief File formats, chosen by the (case-insensitive) extension of the path. */
enum class CloudFormat {
  Pcd,  ///< ".pcd": PCL's format (ascii, binary and binary_compressed are read)
  Ply   ///< ".ply": Stanford polygon format (ascii and binary are read; only the vertex element)
};

/** \brief The format named by the extension of \a path.
 *  \throws InvalidInputError when the extension is neither .pcd nor .ply */
CloudFormat formatFromPath(const std::string& path);

/** \brief Which fields a cloud has, so that a tool can pick the point type to read it as. */
struct CloudFields {
  std::vector<std::string> names;  ///< field names in file order (PLY nx ny nz already mapped to normal_x..z)
  std::size_t points = 0;          ///< width x height
  std::uint32_t width = 0;         ///< as in the file; height > 1 means organized
  std::uint32_t height = 0;        ///< as in the file
  bool has_xyz = false;            ///< x, y and z
  bool has_normals = false;        ///< normal_x, normal_y and normal_z
  bool has_curvature = false;      ///< curvature
  bool has_radius = false;         ///< radius (pss::PointRadius)
  bool has_ellipsoid = false;      ///< every pss::PointEllipsoid field: normals, t1_*, t2_*, a1, a2, a3

  /** \brief Whether a field of this name exists. */
  bool has(const std::string& name) const;
  /** \brief The names separated by spaces, like pcl::getFieldsList. */
  std::string list() const;
};

/** \brief Describes the fields of a loaded blob. */
CloudFields describeFields(const pcl::PCLPointCloud2& cloud);

/** \brief The values of the scalar field \a name of every point (row-major), as double; the
 *  first element of a field with a count above one.
 *  \throws InvalidInputError naming the fields there are when \a name is not one of them */
std::vector<double> fieldValues(const pcl::PCLPointCloud2& cloud, const std::string& name);

/** \brief Reads a .pcd or .ply file into a blob, after checking it.
 *
 *  Before PCL's reader runs, the header is parsed and checked against the file: PCD keys and
 *  their lengths, WIDTH x HEIGHT = POINTS, DATA kind, and that the body holds every declared
 *  point (byte count for binary, line and value count for ascii, block size for
 *  binary_compressed); PLY magic, format, a vertex element, and the same body checks for the
 *  elements up to the vertices. After reading, the point count and the data size of the blob
 *  must match the header.
 *  \param[in]  path        file to read
 *  \param[out] cloud       the points (only the vertex element of a PLY file)
 *  \param[out] origin      when not null: the sensor origin of a PCD file (zero for PLY)
 *  \param[out] orientation when not null: the sensor orientation of a PCD file (identity for PLY)
 *  \throws IOError when the file is missing, unreadable, truncated or malformed
 *  \throws InvalidInputError when the extension is unknown */
void loadCloud(const std::string& path, pcl::PCLPointCloud2& cloud, Eigen::Vector4f* origin = nullptr,
               Eigen::Quaternionf* orientation = nullptr);

/** \brief The fields a typed read into \a PointT requires:
 *  pcl::PointXYZ: x y z; pcl::PointNormal: x y z normal_x normal_y normal_z;
 *  pss::PointRadius: x y z radius; pss::PointEllipsoid: all of its fields.
 *  Other types: x y z, plus the normals when the type has normal fields. */
template <typename PointT>
std::vector<std::string> requiredFields();

/** \brief Converts a blob into a typed cloud, checking that every required field is there.
 *
 *  Unlike pcl::fromPCLPointCloud2 a field stored with another numeric type (a PLY with
 *  double coordinates, say) is converted rather than skipped. Optional fields that the blob
 *  lacks are NaN when they are normals or curvature (unknown, never a fake 0) and
 *  default-initialised otherwise. Organized clouds stay organized; is_dense is recomputed
 *  from the coordinates.
 *  \param[in]  blob   the loaded blob
 *  \param[out] cloud  the typed cloud
 *  \param[in]  source name used in messages (usually the file name)
 *  \throws InvalidInputError naming the first missing required field */
template <typename PointT>
void fromCloud2(const pcl::PCLPointCloud2& blob, pcl::PointCloud<PointT>& cloud, const std::string& source);

/** \brief loadCloud + fromCloud2; the sensor origin and orientation of a PCD file are kept. */
template <typename PointT>
void loadCloud(const std::string& path, pcl::PointCloud<PointT>& cloud);

/** \brief Converts a typed cloud into a blob holding exactly its registered fields, packed
 *  without padding (so files written from it have no "_" fields and no stray bytes). */
template <typename PointT>
void toPackedCloud2(const pcl::PointCloud<PointT>& cloud, pcl::PCLPointCloud2& blob);

/** \brief How saveCloud writes. */
struct SaveOptions {
  bool binary = true;  ///< binary PCD / binary_little_endian PLY; false writes ascii (8 significant digits)
  Eigen::Vector4f origin = Eigen::Vector4f::Zero();                 ///< sensor origin (PCD VIEWPOINT)
  Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();  ///< sensor orientation (PCD VIEWPOINT)
  /** PLY only: lines written as "comment <line>" in the header, after PCL's own comments
   *  (e.g. what a colour map means). A line must not contain a line break. */
  std::vector<std::string> comments;
};

/** \brief Writes a blob to a .pcd or .ply file, atomically.
 *
 *  The cloud is written to a temporary file in the directory of \a path, flushed to disk and
 *  then renamed onto \a path, so readers see the old file or the complete new one, never a
 *  partial one; on any failure the temporary file is removed and \a path is untouched. \a path
 *  may name the file the cloud was read from: it is replaced only once the new one is
 *  complete. A new file gets the permissions 0666 minus the umask; a replaced file keeps its own.
 *  \throws InvalidInputError on an unknown extension or an empty cloud
 *  \throws IOError when the directory does not exist or the file cannot be written */
void saveCloud(const std::string& path, const pcl::PCLPointCloud2& cloud, const SaveOptions& options = SaveOptions());

/** \brief toPackedCloud2 + saveCloud, with the cloud's sensor origin and orientation. */
template <typename PointT>
void saveCloud(const std::string& path, const pcl::PointCloud<PointT>& cloud, bool binary = true);

}  // namespace io
}  // namespace pss

#ifdef PSS_NO_PRECOMPILE
#include <pss/io/impl/cloud_io.hpp>
#endif
