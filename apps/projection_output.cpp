#include "projection_output.h"

#include <pss/io/cloud_io.h>

#include <pcl/common/io.h>

#include <algorithm>
#include <cstring>
#include <utility>
#include <vector>

namespace pss {
namespace tools {

pcl::PCLPointCloud2 withoutField(const pcl::PCLPointCloud2& in, const std::string& name) {
  pcl::PCLPointCloud2 out = in;
  out.fields.clear();
  std::vector<std::pair<std::size_t, std::size_t>> spans;  // offset, size in the input record
  std::uint32_t step = 0;
  for (const pcl::PCLPointField& f : in.fields) {
    if (f.name == name) continue;
    const std::size_t size = pcl::getFieldSize(f.datatype) * std::max<std::uint32_t>(f.count, 1);
    pcl::PCLPointField g = f;
    g.offset = step;
    out.fields.push_back(g);
    spans.emplace_back(f.offset, size);
    step += static_cast<std::uint32_t>(size);
  }
  const std::size_t n = static_cast<std::size_t>(in.width) * in.height;
  out.point_step = step;
  out.row_step = step * in.width;
  out.data.assign(n * step, 0);
  std::uint8_t* dst = out.data.data();
  for (std::size_t i = 0; i < n; ++i)
    for (const auto& [offset, size] : spans) {
      std::memcpy(dst, &in.data[i * in.point_step + offset], size);
      dst += size;
    }
  return out;
}

pcl::PCLPointCloud2 outputBlob(const pcl::PointCloud<pcl::PointNormal>& points,
                               const pcl::PointCloud<pcl::PrincipalCurvatures>& curvatures, bool with_curvature) {
  pcl::PCLPointCloud2 a;
  pss::io::toPackedCloud2(points, a);
  if (!with_curvature) return withoutField(a, "curvature");
  pcl::PCLPointCloud2 b;
  pss::io::toPackedCloud2(curvatures, b);
  // The fields of a, then those of b (pcl::concatenateFields does not keep this order).
  pcl::PCLPointCloud2 out = a;
  for (pcl::PCLPointField f : b.fields) {
    f.offset += a.point_step;
    out.fields.push_back(f);
  }
  out.point_step = a.point_step + b.point_step;
  out.row_step = out.point_step * out.width;
  const std::size_t n = static_cast<std::size_t>(a.width) * a.height;
  out.data.resize(n * out.point_step);
  for (std::size_t i = 0; i < n; ++i) {
    std::memcpy(&out.data[i * out.point_step], &a.data[i * a.point_step], a.point_step);
    std::memcpy(&out.data[i * out.point_step + a.point_step], &b.data[i * b.point_step], b.point_step);
  }
  out.is_dense = a.is_dense && b.is_dense;
  return out;
}

void checkSpreadFromSums(std::size_t finite, const Eigen::Vector3d& sum, const Eigen::Matrix3d& sum_outer,
                         const std::string& input) {
  const double n = static_cast<double>(finite);
  const Eigen::Vector3d mean = sum / n;
  const Eigen::Matrix3d cov = sum_outer / n - mean * mean.transpose();
  if (finite > 1 && !(cov.trace() > 0.0))
    throw pss::InvalidInputError("'" + input + "': all " + std::to_string(finite) + " finite points are identical");
  const Eigen::Vector3d axis = pss::eigenSymmetric3(cov).vectors.col(2);
  const double off_axis = cov.trace() - axis.dot(cov * axis);
  if (finite > 2 && !(off_axis > 1e-10 * cov.trace()))
    throw pss::InvalidInputError("'" + input + "': the " + std::to_string(finite) +
                                 " finite points are collinear; a surface needs a two-dimensional spread");
}

}  // namespace tools
}  // namespace pss
