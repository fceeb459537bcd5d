#pragma once
/** \file cloud_reader.h
 *  \brief Reading a point cloud file in chunks of points, never all at once (binary and ascii
 *  PCD), and writing a binary PCD whose points are streamed in (pss::tiles).
 *
 *  \code
 *  pss::io::CloudChunkReader reader("scan.pcd");        // checks the file as loadCloud does
 *  pcl::PCLPointCloud2 chunk;
 *  while (reader.read(1 << 20, chunk)) {                // at most 2^20 points per chunk
 *    pcl::PointCloud<pcl::PointXYZ> part;
 *    pss::io::fromCloud2(chunk, part, "scan.pcd");      // the values loadCloud gives, in order
 *  }
 *  \endcode
 *  The chunks hold the bytes loadCloud's blob holds, in the same layout (fields, offsets,
 *  point_step): their concatenation is that blob's data. binary_compressed PCD and PLY files
 *  cannot be cut into chunks as they are read (a PCD compresses its whole body as one block);
 *  they are read whole when opened and then handed out in chunks (chunked() is false). */
#include <pcl/PCLPointCloud2.h>

#include <Eigen/Geometry>

#include <cstdint>
#include <fstream>
#include <functional>
#include <ostream>
#include <string>

namespace pss {
namespace io {

struct SaveOptions;

/** \brief A point cloud file read a chunk of points at a time. */
class CloudChunkReader {
public:
  /** \brief Opens and checks \a path (the header and body checks of loadCloud).
   *  \throws IOError when the file is missing, unreadable, truncated or malformed
   *  \throws InvalidInputError when the extension is unknown */
  explicit CloudChunkReader(const std::string& path);
  CloudChunkReader(const CloudChunkReader&) = delete;
  CloudChunkReader& operator=(const CloudChunkReader&) = delete;

  /** \brief The layout of the whole cloud: fields, point_step, width and height, no data. */
  const pcl::PCLPointCloud2& layout() const { return layout_; }
  /** \brief Points in the file (width x height). */
  std::uint64_t size() const { return total_; }
  /** \brief Points handed out so far. */
  std::uint64_t position() const { return position_; }
  /** \brief Whether the file is read chunk by chunk (binary or ascii PCD); false: it was read
   *  whole when opened (binary_compressed PCD, PLY). */
  bool chunked() const { return chunked_; }
  /** \brief The sensor origin of a PCD file (zero for PLY). */
  const Eigen::Vector4f& origin() const { return origin_; }
  /** \brief The sensor orientation of a PCD file (identity for PLY). */
  const Eigen::Quaternionf& orientation() const { return orientation_; }

  /** \brief The next up to \a max_points points (at least one per call), as an unorganized
   *  blob (height 1) of layout(). Returns false, with an empty chunk, at the end of the file.
   *  \throws IOError on a read error or a malformed ascii value */
  bool read(std::size_t max_points, pcl::PCLPointCloud2& chunk);

  /** \brief Starts again at the first point. */
  void rewind();

  /** \brief Whether seek() can start anywhere without reading what lies before: binary PCD
   *  (fixed-size records) and the files read whole; not ascii PCD. */
  bool seekable() const { return !chunked_ || !ascii_; }
  /** \brief Continues at point \a point (0 <= point <= size()); the next read() starts there.
   *  \throws InvalidInputError when the file is not seekable() or \a point is beyond size()
   *  \throws IOError when the file cannot seek there */
  void seek(std::uint64_t point);

private:
  void parseAsciiLine(const std::string& line, std::uint8_t* record);

  std::string path_;
  pcl::PCLPointCloud2 layout_;
  pcl::PCLPointCloud2 whole_;  ///< the whole cloud when !chunked_
  std::ifstream in_;
  std::streamoff data_start_ = 0;
  std::uint64_t total_ = 0;
  std::uint64_t position_ = 0;
  bool chunked_ = true;
  bool ascii_ = false;
  Eigen::Vector4f origin_ = Eigen::Vector4f::Zero();
  Eigen::Quaternionf orientation_ = Eigen::Quaternionf::Identity();
};

/** \brief Writes a binary PCD atomically (as saveCloud: a temporary file renamed onto \a path)
 *  whose header is that of \a layout (fields, width, height; its data is not used) and whose
 *  body \a body writes: exactly width x height x point_step bytes. The result is byte for byte
 *  what saveCloud writes for the same blob in binary. A failure in \a body (an exception or a
 *  wrong byte count) leaves no file at \a path.
 *  \throws InvalidInputError when \a path is not a .pcd path or the layout is empty
 *  \throws IOError when the file cannot be written or \a body wrote another byte count */
void saveBinaryPcdStreamed(const std::string& path, const pcl::PCLPointCloud2& layout, const SaveOptions& options,
                           const std::function<void(std::ostream& out)>& body);

/** \brief saveBinaryPcdStreamed whose \a body also gets the temporary file's path: other
 *  processes may then write parts of the point data in place (at out.tellp() at the call plus
 *  their records' offsets) while \a body writes the rest, and \a body seeks \a out to the end
 *  of the point data when they are done. The byte count is checked at that position. */
void saveBinaryPcdStreamed(const std::string& path, const pcl::PCLPointCloud2& layout, const SaveOptions& options,
                           const std::function<void(std::ostream& out, const std::string& temporary)>& body);

}  // namespace io
}  // namespace pss
