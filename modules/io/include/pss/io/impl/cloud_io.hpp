#pragma once
// Template bodies of cloud_io.h. Needs pcl_common only (no pcl/io).
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>

#include <pcl/common/io.h>
#include <pcl/point_traits.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

namespace pss {
namespace io {
namespace detail {

/** Value of one element of a field of type \a datatype (a pcl::PCLPointField::PointFieldTypes). */
double readValue(const std::uint8_t* src, std::uint8_t datatype);
/** Stores \a value as \a datatype (rounded and clamped for integer types). */
void writeValue(std::uint8_t* dst, std::uint8_t datatype, double value);
/** Throws IOError unless the blob's sizes and field offsets are consistent. */
void checkBlobLayout(const pcl::PCLPointCloud2& blob, const std::string& source);
/** "x y z" */
std::string joinNames(const std::vector<std::string>& names);

template <typename PointT>
const char* pointTypeName() {
  if constexpr (std::is_same<PointT, pcl::PointXYZ>::value) return "pcl::PointXYZ";
  else if constexpr (std::is_same<PointT, pcl::PointNormal>::value) return "pcl::PointNormal";
  else if constexpr (std::is_same<PointT, PointRadius>::value) return "pss::PointRadius";
  else if constexpr (std::is_same<PointT, PointEllipsoid>::value) return "pss::PointEllipsoid";
  else return "the point type";
}

inline bool isNormalOrCurvature(const std::string& name) {
  return name == "normal_x" || name == "normal_y" || name == "normal_z" || name == "curvature";
}

}  // namespace detail

template <typename PointT>
std::vector<std::string> requiredFields() {
  if constexpr (std::is_same<PointT, PointRadius>::value) {
    return {"x", "y", "z", "radius"};
  } else if constexpr (std::is_same<PointT, PointEllipsoid>::value) {
    std::vector<std::string> all;
    for (const auto& f : pcl::getFields<PointT>()) all.push_back(f.name);
    return all;
  } else {
    std::vector<std::string> req;
    for (const auto& f : pcl::getFields<PointT>())
      if (f.name == "x" || f.name == "y" || f.name == "z" || f.name == "normal_x" || f.name == "normal_y" ||
          f.name == "normal_z")
        req.push_back(f.name);
    return req;
  }
}

template <typename PointT>
void fromCloud2(const pcl::PCLPointCloud2& blob, pcl::PointCloud<PointT>& cloud, const std::string& source) {
  detail::checkBlobLayout(blob, source);
  const std::vector<pcl::PCLPointField> target = pcl::getFields<PointT>();
  const std::vector<std::string> required = requiredFields<PointT>();

  struct Copy {
    std::size_t src_offset, dst_offset, elements;
    std::uint8_t src_type, dst_type;
    bool same;  // identical type: copy the bytes (keeps packed rgb etc. bit-exact)
  };
  std::vector<Copy> copies;
  std::vector<std::size_t> nan_fill;  // float offsets of absent normals / curvature
  for (const pcl::PCLPointField& t : target) {
    const auto it = std::find_if(blob.fields.begin(), blob.fields.end(),
                                 [&](const pcl::PCLPointField& f) { return f.name == t.name; });
    if (it == blob.fields.end()) {
      if (std::find(required.begin(), required.end(), t.name) != required.end()) {
        std::vector<std::string> have;
        for (const auto& f : blob.fields) have.push_back(f.name);
        throw InvalidInputError("pss::io::fromCloud2: '" + source + "' has no field '" + t.name + "' (it has: " +
                                (have.empty() ? std::string("none") : detail::joinNames(have)) + "); " +
                                detail::pointTypeName<PointT>() + " needs " + detail::joinNames(required));
      }
      if (t.datatype == pcl::PCLPointField::FLOAT32 && detail::isNormalOrCurvature(t.name))
        nan_fill.push_back(t.offset);
      continue;
    }
    const std::size_t elements = std::min<std::size_t>(std::max<std::uint32_t>(it->count, 1), std::max<std::uint32_t>(t.count, 1));
    copies.push_back({it->offset, t.offset, elements, it->datatype, t.datatype, it->datatype == t.datatype});
  }

  cloud.clear();
  cloud.header = blob.header;
  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  cloud.resize(n);
  cloud.width = blob.width;
  cloud.height = blob.height;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  bool dense = true;
  for (std::uint32_t row = 0; row < blob.height; ++row) {
    for (std::uint32_t col = 0; col < blob.width; ++col) {
      const std::size_t i = static_cast<std::size_t>(row) * blob.width + col;
      const std::uint8_t* src = blob.data.data() + static_cast<std::size_t>(row) * blob.row_step +
                                static_cast<std::size_t>(col) * blob.point_step;
      std::uint8_t* dst = reinterpret_cast<std::uint8_t*>(&cloud[i]);
      for (const Copy& c : copies) {
        const std::size_t src_size = pcl::getFieldSize(c.src_type);
        const std::size_t dst_size = pcl::getFieldSize(c.dst_type);
        if (c.same) {
          std::memcpy(dst + c.dst_offset, src + c.src_offset, src_size * c.elements);
        } else {
          for (std::size_t e = 0; e < c.elements; ++e)
            detail::writeValue(dst + c.dst_offset + e * dst_size, c.dst_type,
                               detail::readValue(src + c.src_offset + e * src_size, c.src_type));
        }
      }
      for (std::size_t off : nan_fill) std::memcpy(dst + off, &nan, sizeof(float));
      if constexpr (pcl::traits::has_xyz<PointT>::value) {
        const PointT& p = cloud[i];
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) dense = false;
      }
    }
  }
  cloud.is_dense = dense;
}

template <typename PointT>
void loadCloud(const std::string& path, pcl::PointCloud<PointT>& cloud) {
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  loadCloud(path, blob, &origin, &orientation);
  fromCloud2(blob, cloud, path);
  cloud.sensor_origin_ = origin;
  cloud.sensor_orientation_ = orientation;
}

template <typename PointT>
void toPackedCloud2(const pcl::PointCloud<PointT>& cloud, pcl::PCLPointCloud2& blob) {
  const std::vector<pcl::PCLPointField> fields = pcl::getFields<PointT>();
  blob = pcl::PCLPointCloud2();
  blob.header = cloud.header;
  blob.width = cloud.width;
  blob.height = cloud.height;
  if (static_cast<std::size_t>(blob.width) * blob.height != cloud.size()) {
    blob.width = static_cast<std::uint32_t>(cloud.size());
    blob.height = 1;
  }
  blob.is_bigendian = false;
  blob.is_dense = cloud.is_dense;
  std::vector<std::size_t> sizes;
  std::uint32_t step = 0;
  for (const pcl::PCLPointField& f : fields) {
    pcl::PCLPointField g = f;
    g.offset = step;
    const std::size_t size = pcl::getFieldSize(f.datatype) * std::max<std::uint32_t>(f.count, 1);
    sizes.push_back(size);
    step += static_cast<std::uint32_t>(size);
    blob.fields.push_back(g);
  }
  blob.point_step = step;
  blob.row_step = step * blob.width;
  blob.data.resize(static_cast<std::size_t>(step) * cloud.size());
  std::uint8_t* out = blob.data.data();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::uint8_t* p = reinterpret_cast<const std::uint8_t*>(&cloud[i]);
    for (std::size_t k = 0; k < fields.size(); ++k) {
      std::memcpy(out, p + fields[k].offset, sizes[k]);
      out += sizes[k];
    }
  }
}

template <typename PointT>
void saveCloud(const std::string& path, const pcl::PointCloud<PointT>& cloud, bool binary) {
  pcl::PCLPointCloud2 blob;
  toPackedCloud2(cloud, blob);
  SaveOptions options;
  options.binary = binary;
  options.origin = cloud.sensor_origin_;
  options.orientation = cloud.sensor_orientation_;
  saveCloud(path, blob, options);
}

}  // namespace io
}  // namespace pss
