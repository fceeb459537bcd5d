// Checked PCD/PLY reading and atomic writing; explicit instantiations for the library's types.
#define PCL_NO_PRECOMPILE
#include <pss/common/detail/util.h>
#include <pss/io/cloud_io.h>
#include <pss/io/impl/cloud_io.hpp>

#include "atomic_file.h"
#include "file_checks.h"

#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

namespace fs = std::filesystem;

namespace pss {
namespace io {

namespace {

using detail::quoted;

std::string lower(std::string s) {
  s = pss::detail::toLower(s);
  return s;
}

}  // namespace

namespace detail {

double readValue(const std::uint8_t* src, std::uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8: { std::int8_t v; std::memcpy(&v, src, 1); return v; }
    case pcl::PCLPointField::UINT8: { std::uint8_t v; std::memcpy(&v, src, 1); return v; }
    case pcl::PCLPointField::INT16: { std::int16_t v; std::memcpy(&v, src, 2); return v; }
    case pcl::PCLPointField::UINT16: { std::uint16_t v; std::memcpy(&v, src, 2); return v; }
    case pcl::PCLPointField::INT32: { std::int32_t v; std::memcpy(&v, src, 4); return v; }
    case pcl::PCLPointField::UINT32: { std::uint32_t v; std::memcpy(&v, src, 4); return v; }
    case pcl::PCLPointField::INT64: { std::int64_t v; std::memcpy(&v, src, 8); return static_cast<double>(v); }
    case pcl::PCLPointField::UINT64: { std::uint64_t v; std::memcpy(&v, src, 8); return static_cast<double>(v); }
    case pcl::PCLPointField::FLOAT32: { float v; std::memcpy(&v, src, 4); return v; }
    case pcl::PCLPointField::FLOAT64: { double v; std::memcpy(&v, src, 8); return v; }
    default: return std::numeric_limits<double>::quiet_NaN();
  }
}

template <typename T>
void storeInteger(std::uint8_t* dst, double value) {
  T v = 0;
  if (std::isfinite(value)) {
    const double lo = static_cast<double>(std::numeric_limits<T>::lowest());
    const double hi = static_cast<double>(std::numeric_limits<T>::max());
    v = static_cast<T>(std::min(hi, std::max(lo, std::round(value))));
  }
  std::memcpy(dst, &v, sizeof(T));
}

void writeValue(std::uint8_t* dst, std::uint8_t datatype, double value) {
  switch (datatype) {
    case pcl::PCLPointField::INT8: storeInteger<std::int8_t>(dst, value); break;
    case pcl::PCLPointField::UINT8: storeInteger<std::uint8_t>(dst, value); break;
    case pcl::PCLPointField::INT16: storeInteger<std::int16_t>(dst, value); break;
    case pcl::PCLPointField::UINT16: storeInteger<std::uint16_t>(dst, value); break;
    case pcl::PCLPointField::INT32: storeInteger<std::int32_t>(dst, value); break;
    case pcl::PCLPointField::UINT32: storeInteger<std::uint32_t>(dst, value); break;
    case pcl::PCLPointField::INT64: storeInteger<std::int64_t>(dst, value); break;
    case pcl::PCLPointField::UINT64: storeInteger<std::uint64_t>(dst, value); break;
    case pcl::PCLPointField::FLOAT32: { const float v = static_cast<float>(value); std::memcpy(dst, &v, 4); break; }
    case pcl::PCLPointField::FLOAT64: std::memcpy(dst, &value, 8); break;
    default: break;
  }
}

void checkBlobLayout(const pcl::PCLPointCloud2& blob, const std::string& source) {
  const std::string fn = "pss::io::fromCloud2";
  if (blob.is_bigendian) throw IOError(fn + ": " + quoted(source) + ": big-endian point data is not supported");
  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  if (n == 0) return;
  if (blob.row_step < static_cast<std::size_t>(blob.width) * blob.point_step ||
      blob.data.size() < static_cast<std::size_t>(blob.height) * blob.row_step)
    throw IOError(fn + ": " + quoted(source) + ": the point data is shorter than width x height (" +
                  std::to_string(blob.width) + " x " + std::to_string(blob.height) + ") points");
  for (const pcl::PCLPointField& f : blob.fields) {
    const std::size_t size = pcl::getFieldSize(f.datatype);
    if (size == 0) throw IOError(fn + ": " + quoted(source) + ": field '" + f.name + "' has an unknown type");
    if (f.offset + size * std::max<std::uint32_t>(f.count, 1) > blob.point_step)
      throw IOError(fn + ": " + quoted(source) + ": field '" + f.name + "' lies outside the point record");
  }
}

std::string joinNames(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : " ") + n;
  return s;
}

}  // namespace detail

CloudFormat formatFromPath(const std::string& path) {
  const std::string ext = lower(fs::path(path).extension().string());
  if (ext == ".pcd") return CloudFormat::Pcd;
  if (ext == ".ply") return CloudFormat::Ply;
  throw InvalidInputError("pss::io::formatFromPath: " + quoted(path) + " has the unknown extension '" + ext +
                          "' (expected .pcd or .ply)");
}

bool CloudFields::has(const std::string& name) const {
  return std::find(names.begin(), names.end(), name) != names.end();
}

std::string CloudFields::list() const { return detail::joinNames(names); }

CloudFields describeFields(const pcl::PCLPointCloud2& cloud) {
  CloudFields f;
  for (const pcl::PCLPointField& p : cloud.fields) f.names.push_back(p.name);
  f.width = cloud.width;
  f.height = cloud.height;
  f.points = static_cast<std::size_t>(cloud.width) * cloud.height;
  const auto all = [&](std::initializer_list<const char*> names) {
    for (const char* n : names)
      if (!f.has(n)) return false;
    return true;
  };
  f.has_xyz = all({"x", "y", "z"});
  f.has_normals = all({"normal_x", "normal_y", "normal_z"});
  f.has_curvature = f.has("curvature");
  f.has_radius = f.has("radius");
  f.has_ellipsoid = f.has_normals && all({"t1_x", "t1_y", "t1_z", "t2_x", "t2_y", "t2_z", "a1", "a2", "a3"});
  return f;
}

std::vector<double> fieldValues(const pcl::PCLPointCloud2& cloud, const std::string& name) {
  const std::string fn = "pss::io::fieldValues: ";
  const auto f = std::find_if(cloud.fields.begin(), cloud.fields.end(),
                              [&](const pcl::PCLPointField& p) { return p.name == name; });
  if (f == cloud.fields.end())
    throw InvalidInputError(fn + "the cloud has no field '" + name + "' (it has: " + describeFields(cloud).list() + ")");
  detail::checkBlobLayout(cloud, "cloud");
  const std::size_t n = static_cast<std::size_t>(cloud.width) * cloud.height;
  std::vector<double> out(n);
  for (std::uint32_t r = 0; r < cloud.height; ++r)
    for (std::uint32_t c = 0; c < cloud.width; ++c)
      out[static_cast<std::size_t>(r) * cloud.width + c] =
          detail::readValue(&cloud.data[static_cast<std::size_t>(r) * cloud.row_step +
                                        static_cast<std::size_t>(c) * cloud.point_step + f->offset],
                            f->datatype);
  return out;
}

void loadCloud(const std::string& path, pcl::PCLPointCloud2& cloud, Eigen::Vector4f* origin,
               Eigen::Quaternionf* orientation) {
  const std::string fn = "pss::io::loadCloud";
  const CloudFormat format = formatFromPath(path);
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) throw IOError(fn + ": " + quoted(path) + " does not exist");
  if (fs::is_directory(st)) throw IOError(fn + ": " + quoted(path) + " is a directory, not a point cloud file");
  if (::access(path.c_str(), R_OK) != 0)
    throw IOError(fn + ": " + quoted(path) + " cannot be read: " + std::strerror(errno));

  std::uint64_t declared = 0, grid = 0;
  if (format == CloudFormat::Pcd)
    detail::checkPcdFile(path, declared);
  else
    detail::checkPlyFile(path, declared, grid);

  Eigen::Vector4f o = Eigen::Vector4f::Zero();
  Eigen::Quaternionf q = Eigen::Quaternionf::Identity();
  pcl::PCLPointCloud2 blob;
  int rc = -1;
  try {
    if (format == CloudFormat::Pcd) {
      pcl::PCDReader reader;
      int version = 0;
      rc = reader.read(path, blob, o, q, version);
    } else {
      pcl::PLYReader reader;
      int version = 0;
      rc = reader.read(path, blob, o, q, version);
      // PLY has no viewpoint: PCL's reader leaves an all-zero orientation in some versions.
      o = Eigen::Vector4f::Zero();
      q = Eigen::Quaternionf::Identity();
    }
  } catch (const std::exception& e) {
    throw IOError(fn + ": " + quoted(path) + " could not be parsed: " + e.what());
  }
  if (rc < 0)
    throw IOError(fn + ": " + quoted(path) + " could not be parsed by PCL's " +
                  (format == CloudFormat::Pcd ? "PCD" : "PLY") + " reader (malformed file)");
  const std::uint64_t n = static_cast<std::uint64_t>(blob.width) * blob.height;
  if (n != declared && !(grid > 0 && n == grid && blob.height > 1))
    throw IOError(fn + ": " + quoted(path) + ": the header declares " + std::to_string(declared) + " points but " +
                  std::to_string(n) + " were read");
  if (blob.data.size() < n * blob.point_step)
    throw IOError(fn + ": " + quoted(path) + ": " + std::to_string(blob.data.size()) + " bytes of point data read, " +
                  std::to_string(n * blob.point_step) + " expected");
  if (!q.coeffs().allFinite() || q.norm() < 1e-6f) q = Eigen::Quaternionf::Identity();
  cloud = std::move(blob);
  if (origin) *origin = o;
  if (orientation) *orientation = q;
}

namespace {

/** Rewrites the PLY file \a tmp with "comment <line>" lines after its format line (PCL's
 *  writer has no way to add comments). Returns "" or why it failed. */
std::string insertPlyComments(const std::string& tmp, const std::vector<std::string>& comments) {
  std::string bytes;
  {
    std::ifstream in(tmp, std::ios::binary);
    if (!in) return "cannot read back the temporary file";
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::size_t format = bytes.find("\nformat ");
  const std::size_t end = format == std::string::npos ? format : bytes.find('\n', format + 1);
  if (end == std::string::npos) return "PCL's writer produced a PLY header without a format line";
  std::string lines;
  for (const std::string& c : comments) lines += "comment " + c + "\n";
  bytes.insert(end + 1, lines);
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  return out ? "" : "cannot write the header comments (disk full?)";
}

}  // namespace

void saveCloud(const std::string& path, const pcl::PCLPointCloud2& cloud, const SaveOptions& options) {
  const std::string fn = "pss::io::saveCloud";
  const CloudFormat format = formatFromPath(path);
  const std::size_t n = static_cast<std::size_t>(cloud.width) * cloud.height;
  if (n == 0) throw InvalidInputError(fn + ": refusing to write the empty cloud to " + quoted(path));
  if (cloud.fields.empty()) throw InvalidInputError(fn + ": the cloud for " + quoted(path) + " has no fields");
  if (cloud.data.size() < n * cloud.point_step)
    throw InvalidInputError(fn + ": the cloud for " + quoted(path) + " has less data than width x height points");

  for (const std::string& c : options.comments)
    if (c.find_first_of("\r\n") != std::string::npos)
      throw InvalidInputError(fn + ": a header comment for " + quoted(path) + " contains a line break");
  if (!options.comments.empty() && format != CloudFormat::Ply)
    throw InvalidInputError(fn + ": header comments are written to PLY files only, not to " + quoted(path));

  detail::writeAtomically(fn, path, [&](const std::string& tmp) -> std::string {
    int rc;
    if (format == CloudFormat::Pcd) {
      pcl::PCDWriter writer;
      rc = options.binary ? writer.writeBinary(tmp, cloud, options.origin, options.orientation)
                          : writer.writeASCII(tmp, cloud, options.origin, options.orientation, 8);
    } else {
      pcl::PLYWriter writer;
      rc = options.binary ? writer.writeBinary(tmp, cloud, options.origin, options.orientation, false)
                          : writer.writeASCII(tmp, cloud, options.origin, options.orientation, 8, false);
    }
    if (rc < 0) return "PCL's writer failed (disk full or not writable?)";
    if (!options.comments.empty()) return insertPlyComments(tmp, options.comments);
    return "";
  });
}

// Explicit instantiations.
#define PSS_IO_INSTANTIATE(T)                                                                        \
  template std::vector<std::string> requiredFields<T>();                                             \
  template void fromCloud2<T>(const pcl::PCLPointCloud2&, pcl::PointCloud<T>&, const std::string&); \
  template void loadCloud<T>(const std::string&, pcl::PointCloud<T>&);                               \
  template void toPackedCloud2<T>(const pcl::PointCloud<T>&, pcl::PCLPointCloud2&);                  \
  template void saveCloud<T>(const std::string&, const pcl::PointCloud<T>&, bool);

PSS_IO_INSTANTIATE(pcl::PointXYZ)
PSS_IO_INSTANTIATE(pcl::PointNormal)
PSS_IO_INSTANTIATE(pcl::Normal)
PSS_IO_INSTANTIATE(pcl::PrincipalCurvatures)
PSS_IO_INSTANTIATE(pss::PointRadius)
PSS_IO_INSTANTIATE(pss::PointEllipsoid)

}  // namespace io
}  // namespace pss
