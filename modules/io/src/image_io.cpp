#include <pss/io/image_io.h>

#include "atomic_file.h"

#include <pss/common/exceptions.h>

#include <pcl/io/png_io.h>

#include <png.h>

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

using detail::quoted;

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
  detail::writeAtomically(fn, path, [&](const std::string& tmp) -> std::string {
    pcl::io::saveRgbPNGFile(tmp, image.data.data(), image.width, image.height);
    return looksComplete(tmp, image.width, image.height) ? "" : "the PNG encoder failed (disk full or not writable?)";
  });
}

RgbImage loadRgbPng(const std::string& path) {
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&png, path.c_str()))
    throw IOError("pss::io::loadRgbPng: cannot read " + quoted(path) + ": " + png.message);
  png.format = PNG_FORMAT_RGB;
  RgbImage image;
  image.width = static_cast<int>(png.width);
  image.height = static_cast<int>(png.height);
  image.data.resize(PNG_IMAGE_SIZE(png));
  if (!png_image_finish_read(&png, nullptr, image.data.data(), 0, nullptr)) {
    const std::string message = png.message;
    png_image_free(&png);
    throw IOError("pss::io::loadRgbPng: cannot decode " + quoted(path) + ": " + message);
  }
  return image;
}

}  // namespace io
}  // namespace pss
