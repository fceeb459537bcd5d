// Chunked reading of PCD files and the streamed binary PCD writer (cloud_reader.h).
#include <pss/io/cloud_reader.h>

#include <pss/io/cloud_io.h>

#include "atomic_file.h"
#include "file_checks.h"

#include <pss/common/exceptions.h>

#include <pcl/io/pcd_io.h>

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <sstream>

namespace pss {
namespace io {
namespace {



/** One ascii value into \a dst as PCL's PCD reader stores it (nan for "nan", numbers parsed
 *  in the C locale, integers of the field's type). */
bool storeAscii(const char* text, std::uint8_t datatype, std::uint8_t* dst) {
  char* end = nullptr;
  errno = 0;
  switch (datatype) {
    case pcl::PCLPointField::FLOAT32: {
      const float v = std::strtof(text, &end);
      std::memcpy(dst, &v, 4);
      break;
    }
    case pcl::PCLPointField::FLOAT64: {
      const double v = std::strtod(text, &end);
      std::memcpy(dst, &v, 8);
      break;
    }
    case pcl::PCLPointField::INT8: { const auto v = static_cast<std::int8_t>(std::strtol(text, &end, 10)); std::memcpy(dst, &v, 1); break; }
    case pcl::PCLPointField::UINT8: { const auto v = static_cast<std::uint8_t>(std::strtoul(text, &end, 10)); std::memcpy(dst, &v, 1); break; }
    case pcl::PCLPointField::INT16: { const auto v = static_cast<std::int16_t>(std::strtol(text, &end, 10)); std::memcpy(dst, &v, 2); break; }
    case pcl::PCLPointField::UINT16: { const auto v = static_cast<std::uint16_t>(std::strtoul(text, &end, 10)); std::memcpy(dst, &v, 2); break; }
    case pcl::PCLPointField::INT32: { const auto v = static_cast<std::int32_t>(std::strtol(text, &end, 10)); std::memcpy(dst, &v, 4); break; }
    case pcl::PCLPointField::UINT32: { const auto v = static_cast<std::uint32_t>(std::strtoul(text, &end, 10)); std::memcpy(dst, &v, 4); break; }
    case pcl::PCLPointField::INT64: { const auto v = static_cast<std::int64_t>(std::strtoll(text, &end, 10)); std::memcpy(dst, &v, 8); break; }
    case pcl::PCLPointField::UINT64: { const auto v = static_cast<std::uint64_t>(std::strtoull(text, &end, 10)); std::memcpy(dst, &v, 8); break; }
    default: return false;
  }
  return end != text && *end == '\0';
}

}  // namespace

CloudChunkReader::CloudChunkReader(const std::string& path) : path_(path) {
  const std::string fn = "pss::io::CloudChunkReader";
  const CloudFormat format = formatFromPath(path);
  if (format == CloudFormat::Ply) {
    // PLY: read whole, handed out in chunks (the checks are loadCloud's).
    loadCloud(path, whole_, &origin_, &orientation_);
    layout_ = whole_;
    layout_.data.clear();
    total_ = static_cast<std::uint64_t>(whole_.width) * whole_.height;
    chunked_ = false;
    return;
  }
  // The checks of loadCloud first (missing, unreadable, truncated, malformed).
  {
    std::error_code ec;
    const std::filesystem::file_status st = std::filesystem::status(path, ec);
    if (!std::filesystem::exists(st)) throw IOError(fn + ": " + detail::quoted(path) + " does not exist");
    if (std::filesystem::is_directory(st))
      throw IOError(fn + ": " + detail::quoted(path) + " is a directory, not a point cloud file");
    std::uint64_t declared = 0;
    detail::checkPcdFile(path, declared);
    total_ = declared;
  }
  pcl::PCDReader reader;
  int version = 0, data_type = 0;
  unsigned int data_idx = 0;
  if (reader.readHeader(path, layout_, origin_, orientation_, version, data_type, data_idx) < 0)
    throw IOError(fn + ": " + detail::quoted(path) + " could not be parsed by PCL's PCD reader (malformed header)");
  if (!orientation_.coeffs().allFinite() || orientation_.norm() < 1e-6f) orientation_ = Eigen::Quaternionf::Identity();
  layout_.data.clear();
  if (static_cast<std::uint64_t>(layout_.width) * layout_.height != total_)
    throw IOError(fn + ": " + detail::quoted(path) + ": WIDTH x HEIGHT does not match POINTS");
  if (data_type == 2) {  // binary_compressed: one compressed block
    loadCloud(path, whole_, &origin_, &orientation_);
    chunked_ = false;
    return;
  }
  ascii_ = data_type == 0;
  in_.open(path, std::ios::binary);
  if (!in_) throw IOError(fn + ": " + detail::quoted(path) + " cannot be opened");
  data_start_ = static_cast<std::streamoff>(data_idx);
  in_.seekg(data_start_);
  if (!in_) throw IOError(fn + ": " + detail::quoted(path) + ": cannot seek to the point data");
}

void CloudChunkReader::rewind() {
  position_ = 0;
  if (!chunked_) return;
  in_.clear();
  in_.seekg(data_start_);
}

void CloudChunkReader::seek(std::uint64_t point) {
  const std::string fn = "pss::io::CloudChunkReader::seek";
  if (!seekable()) throw InvalidInputError(fn + ": " + detail::quoted(path_) + " is ascii: it can only be read in order");
  if (point > total_)
    throw InvalidInputError(fn + ": point " + std::to_string(point) + " is beyond the " + std::to_string(total_) +
                            " points of " + detail::quoted(path_));
  position_ = point;
  if (!chunked_) return;
  in_.clear();
  in_.seekg(data_start_ + static_cast<std::streamoff>(point * layout_.point_step));
  if (!in_) throw IOError(fn + ": " + detail::quoted(path_) + ": cannot seek to point " + std::to_string(point));
}

void CloudChunkReader::parseAsciiLine(const std::string& line, std::uint8_t* record) {
  std::istringstream tokens(line);
  std::string t;
  for (const pcl::PCLPointField& f : layout_.fields) {
    const std::size_t size = pcl::getFieldSize(f.datatype);
    for (std::uint32_t c = 0; c < std::max<std::uint32_t>(f.count, 1); ++c) {
      if (!(tokens >> t))
        throw IOError("pss::io::CloudChunkReader: " + detail::quoted(path_) + ": point " + std::to_string(position_) +
                      " has too few values");
      std::uint8_t* dst = record + f.offset + c * size;
      if (t == "nan" || t == "NaN" || t == "-nan") {
        if (f.datatype == pcl::PCLPointField::FLOAT32) {
          const float v = std::numeric_limits<float>::quiet_NaN();
          std::memcpy(dst, &v, 4);
          continue;
        }
        if (f.datatype == pcl::PCLPointField::FLOAT64) {
          const double v = std::numeric_limits<double>::quiet_NaN();
          std::memcpy(dst, &v, 8);
          continue;
        }
      }
      if (!storeAscii(t.c_str(), f.datatype, dst))
        throw IOError("pss::io::CloudChunkReader: " + detail::quoted(path_) + ": point " + std::to_string(position_) +
                      ": '" + t + "' is not a value of field '" + f.name + "'");
    }
  }
}

bool CloudChunkReader::read(std::size_t max_points, pcl::PCLPointCloud2& chunk) {
  const std::string fn = "pss::io::CloudChunkReader::read";
  const std::uint64_t left = total_ - position_;
  const std::size_t m = static_cast<std::size_t>(std::min<std::uint64_t>(left, std::max<std::size_t>(max_points, 1)));
  chunk.header = layout_.header;
  chunk.fields = layout_.fields;
  chunk.point_step = layout_.point_step;
  chunk.is_bigendian = layout_.is_bigendian;
  chunk.height = 1;
  chunk.width = static_cast<std::uint32_t>(m);
  chunk.row_step = chunk.point_step * chunk.width;
  chunk.is_dense = layout_.is_dense;
  const std::size_t step = layout_.point_step;
  chunk.data.resize(m * step);
  if (m == 0) return false;
  if (!chunked_) {
    std::memcpy(chunk.data.data(), whole_.data.data() + position_ * step, m * step);
  } else if (!ascii_) {
    in_.read(reinterpret_cast<char*>(chunk.data.data()), static_cast<std::streamsize>(m * step));
    if (in_.gcount() != static_cast<std::streamsize>(m * step))
      throw IOError(fn + ": " + detail::quoted(path_) + ": the file ends before point " + std::to_string(total_));
  } else {
    std::fill(chunk.data.begin(), chunk.data.end(), 0);
    std::string line;
    std::size_t got = 0;
    while (got < m && std::getline(in_, line)) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.find_first_not_of(" \t") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
      parseAsciiLine(line, chunk.data.data() + got * step);
      ++got;
      ++position_;
    }
    position_ -= got;
    if (got != m)
      throw IOError(fn + ": " + detail::quoted(path_) + ": the file ends before point " + std::to_string(total_));
  }
  position_ += m;
  return true;
}

void saveBinaryPcdStreamed(const std::string& path, const pcl::PCLPointCloud2& layout, const SaveOptions& options,
                           const std::function<void(std::ostream& out)>& body) {
  saveBinaryPcdStreamed(path, layout, options, [&](std::ostream& out, const std::string&) { body(out); });
}

void saveBinaryPcdStreamed(const std::string& path, const pcl::PCLPointCloud2& layout, const SaveOptions& options,
                           const std::function<void(std::ostream& out, const std::string& temporary)>& body) {
  const std::string fn = "pss::io::saveBinaryPcdStreamed";
  if (formatFromPath(path) != CloudFormat::Pcd)
    throw InvalidInputError(fn + ": " + detail::quoted(path) + " is not a .pcd path");
  const std::uint64_t n = static_cast<std::uint64_t>(layout.width) * layout.height;
  if (n == 0 || layout.fields.empty())
    throw InvalidInputError(fn + ": refusing to write the empty cloud to " + detail::quoted(path));
  detail::writeAtomically(fn, path, [&](const std::string& tmp) -> std::string {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return "cannot open the temporary file";
    pcl::PCDWriter writer;
    std::ostringstream header;
    header.imbue(std::locale::classic());
    header << writer.generateHeaderBinary(layout, options.origin, options.orientation) << "DATA binary\n";
    const std::string h = header.str();
    out.write(h.data(), static_cast<std::streamsize>(h.size()));
    const std::streamoff start = out.tellp();
    body(out, tmp);
    out.flush();
    const std::streamoff written = out.tellp() - start;
    if (!out) return "writing the point data failed (disk full?)";
    if (static_cast<std::uint64_t>(written) != n * layout.point_step)
      return std::to_string(written) + " bytes of point data written, " + std::to_string(n * layout.point_step) +
             " expected";
    // PCL's binary writer maps the data at the first page boundary after the header and
    // leaves the file that long: the same zeros at the end.
    const std::size_t page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
    const std::size_t pad = (h.size() + page - 1) / page * page - h.size();
    const std::string zeros(pad, '\0');
    out.write(zeros.data(), static_cast<std::streamsize>(zeros.size()));
    out.close();
    return out ? "" : "closing the file failed (disk full?)";
  });
}

}  // namespace io
}  // namespace pss
