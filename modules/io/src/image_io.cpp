#include <pss/io/image_io.h>

#include <pss/common/exceptions.h>

#include <pcl/io/png_io.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

namespace pss {
namespace io {
namespace {

namespace fs = std::filesystem;

std::string quoted(const std::string& path) { return "'" + path + "'"; }

mode_t currentUmask() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("Umask:", 0) == 0) return static_cast<mode_t>(std::strtol(line.c_str() + 6, nullptr, 8));
  return 022;
}

bool syncPath(const std::string& path, int flags) {
  const int fd = ::open(path.c_str(), flags);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  ::close(fd);
  return ok;
}

std::uint32_t bigEndian(const unsigned char* p) {
  return (std::uint32_t(p[0]) << 24) | (std::uint32_t(p[1]) << 16) | (std::uint32_t(p[2]) << 8) | std::uint32_t(p[3]);
}

/** The encoder reports no errors: check that what it wrote is a PNG of the right size with an
 *  end chunk (a short write leaves the file truncated). */
bool looksComplete(const std::string& path, int width, int height) {
  std::ifstream in(path, std::ios::binary);
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  static const unsigned char signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  static const unsigned char iend[8] = {0, 0, 0, 0, 'I', 'E', 'N', 'D'};
  if (bytes.size() < 8 + 25 + 12) return false;
  if (std::memcmp(bytes.data(), signature, 8) != 0 || std::memcmp(&bytes[12], "IHDR", 4) != 0) return false;
  if (bigEndian(&bytes[16]) != std::uint32_t(width) || bigEndian(&bytes[20]) != std::uint32_t(height)) return false;
  return std::memcmp(&bytes[bytes.size() - 12], iend, 8) == 0;
}

}  // namespace

RgbImage::RgbImage(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) : width(w), height(h) {
  if (w <= 0 || h <= 0)
    throw InvalidInputError("RgbImage: size " + std::to_string(w) + " x " + std::to_string(h) + " must be positive");
  data.resize(3 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (std::size_t i = 0; i < data.size(); i += 3) data[i] = r, data[i + 1] = g, data[i + 2] = b;
}

void saveRgbPng(const std::string& path, const RgbImage& image) {
  const std::string fn = "saveRgbPng";
  if (image.width <= 0 || image.height <= 0)
    throw InvalidInputError(fn + ": refusing to write the empty image (" + std::to_string(image.width) + " x " +
                            std::to_string(image.height) + ") to " + quoted(path));
  if (image.data.size() != 3 * static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
    throw InvalidInputError(fn + ": the image for " + quoted(path) + " has " + std::to_string(image.data.size()) +
                            " bytes, expected 3 x " + std::to_string(image.width) + " x " +
                            std::to_string(image.height));
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw IOError(fn + ": cannot write " + quoted(path) + ": the directory " + quoted(dir.string()) + " does not exist");
  if (fs::is_directory(target, ec)) throw IOError(fn + ": cannot write " + quoted(path) + ": it is a directory");

  mode_t mode = 0666 & ~currentUmask();
  struct stat old_stat;
  if (::stat(path.c_str(), &old_stat) == 0) mode = old_stat.st_mode & 07777;
  std::string tmp = (dir / ("." + target.filename().string() + ".tmp.XXXXXX")).string();
  const int fd = ::mkstemp(&tmp[0]);
  if (fd < 0) throw IOError(fn + ": cannot create a temporary file in " + quoted(dir.string()) + ": " + std::strerror(errno));
  ::fchmod(fd, mode);
  ::close(fd);
  const auto fail = [&](const std::string& why) {
    std::remove(tmp.c_str());
    return IOError(fn + ": cannot write " + quoted(path) + ": " + why);
  };
  try {
    pcl::io::saveRgbPNGFile(tmp, image.data.data(), image.width, image.height);
  } catch (const std::exception& e) {
    throw fail(e.what());
  }
  if (!looksComplete(tmp, image.width, image.height)) throw fail("the PNG encoder failed (disk full or not writable?)");
  if (!syncPath(tmp, O_RDONLY)) throw fail(std::string("fsync failed: ") + std::strerror(errno));
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw fail(std::string("rename failed: ") + std::strerror(errno));
  syncPath(dir.string(), O_RDONLY | O_DIRECTORY);  // make the rename itself durable; best effort
}

}  // namespace io
}  // namespace pss
