#pragma once
/** \file image_io.h
 *  \brief Atomic writing of 8-bit RGB images as PNG files (for renderings).
 *
 *  Like saveCloud, a written file appears complete or not at all: the image goes to a
 *  temporary file beside the target, is checked, synced and renamed over it. Needs no PCL
 *  header here; the encoder (pcl_io's PNG writer, libpng) stays in the .cpp. */
#include <cstdint>
#include <string>
#include <vector>

namespace pss {
namespace io {

/** \brief An 8-bit RGB image, rows from the top, pixels left to right, 3 bytes per pixel. */
struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> data;  ///< 3 x width x height bytes

  RgbImage() = default;
  /** \brief A width x height image filled with (r, g, b). */
  RgbImage(int w, int h, std::uint8_t r = 0, std::uint8_t g = 0, std::uint8_t b = 0);
  std::uint8_t* pixel(int x, int y) { return &data[3 * (static_cast<std::size_t>(y) * width + x)]; }
  const std::uint8_t* pixel(int x, int y) const { return &data[3 * (static_cast<std::size_t>(y) * width + x)]; }
};

/** \brief Writes \a image to \a path as an 8-bit RGB PNG (temporary file + rename).
 *  \throws InvalidInputError on an empty image or one whose data size is not 3 x width x height
 *  \throws IOError when the directory does not exist, the path is a directory, or writing,
 *  syncing or renaming fails (no file is left behind) */
void saveRgbPng(const std::string& path, const RgbImage& image);

/** \brief Reads an 8-bit PNG (any colour type, converted to RGB; alpha dropped).
 *  \throws IOError naming the file when it cannot be read or is not a PNG */
RgbImage loadRgbPng(const std::string& path);

}  // namespace io
}  // namespace pss
