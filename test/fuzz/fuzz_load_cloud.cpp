// libFuzzer target: pss::io::loadCloud on arbitrary bytes. The bytes are written to a temporary
// file (".ply" when they start with "ply", else ".pcd"), loaded, and converted into every point
// type the tools read. pss::IOError / pss::InvalidInputError (pcl::PCLException) are the
// expected outcome of bad bytes; anything else (a crash, a sanitizer report, another
// exception, a hang) is a bug.
#include <pss/common/exceptions.h>
#include <pss/common/point_types.h>
#include <pss/io/cloud_io.h>

#include <pcl/console/print.h>
#include <pcl/point_types.h>

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

namespace {

// Never destroyed: the exit handler that removes the directory runs after static destructors.
const std::string& tempDir() {
  static const std::string* const dir = [] {
    std::string t = (std::filesystem::temp_directory_path() / "pss_fuzz_load_XXXXXX").string();
    if (!::mkdtemp(&t[0])) std::abort();
    return new std::string(t);
  }();
  static const bool cleanup = [] {
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(*dir, ec);
    });
    return true;
  }();
  (void)cleanup;
  return *dir;
}

template <typename PointT>
void convert(const pcl::PCLPointCloud2& blob) {
  pcl::PointCloud<PointT> cloud;
  try {
    pss::io::fromCloud2(blob, cloud, "fuzz");
  } catch (const pcl::PCLException&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);  // PCL's readers print every failure
  tempDir();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const bool ply = size >= 3 && std::memcmp(data, "ply", 3) == 0;
  const std::string path = tempDir() + (ply ? "/input.ply" : "/input.pcd");
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);

  pcl::PCLPointCloud2 blob;
  try {
    pss::io::loadCloud(path, blob);
  } catch (const pcl::PCLException&) {
    return 0;
  }
  const pss::io::CloudFields fields = pss::io::describeFields(blob);
  (void)fields.list();
  convert<pcl::PointXYZ>(blob);
  convert<pcl::PointNormal>(blob);
  convert<pss::PointRadius>(blob);
  convert<pss::PointEllipsoid>(blob);
  return 0;
}
