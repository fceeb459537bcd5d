// Tests of pss/io/image_io.h: a complete PNG of the right size, atomic replacement, and the
// error cases (nothing is left behind).
#include <pss/common/exceptions.h>
#include <pss/io/image_io.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace fs = std::filesystem;

namespace {

std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

fs::path tempDir() {
  std::string tmpl = (fs::temp_directory_path() / "pss_image_io_XXXXXX").string();
  EXPECT_NE(::mkdtemp(&tmpl[0]), nullptr);
  return tmpl;
}

TEST(ImageIo, WritesCompletePngAndReplacesAtomically) {
  const fs::path dir = tempDir();
  pss::io::RgbImage image(7, 5, 10, 20, 30);
  image.pixel(6, 4)[0] = 255;
  const fs::path out = dir / "a.png";
  pss::io::saveRgbPng(out.string(), image);
  const std::string a = readFile(out);
  ASSERT_GT(a.size(), 45u);
  EXPECT_EQ(a.compare(0, 8, "\x89PNG\r\n\x1a\n"), 0);
  EXPECT_EQ(a.compare(12, 4, "IHDR"), 0);
  EXPECT_EQ(static_cast<unsigned char>(a[19]), 7u);
  EXPECT_EQ(static_cast<unsigned char>(a[23]), 5u);
  EXPECT_EQ(a.compare(a.size() - 8, 4, "IEND"), 0);
  pss::io::saveRgbPng(out.string(), pss::io::RgbImage(3, 3));  // replaced in place
  EXPECT_EQ(static_cast<unsigned char>(readFile(out)[19]), 3u);
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);  // no temporary left
  fs::remove_all(dir);
}

TEST(ImageIo, ReadsBackWhatItWrote) {
  const fs::path dir = tempDir();
  pss::io::RgbImage image(9, 4);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 9; ++x)
      for (int c = 0; c < 3; ++c) image.pixel(x, y)[c] = static_cast<std::uint8_t>(17 * x + 61 * y + 101 * c);
  pss::io::saveRgbPng((dir / "r.png").string(), image);
  const pss::io::RgbImage back = pss::io::loadRgbPng((dir / "r.png").string());
  EXPECT_EQ(back.width, 9);
  EXPECT_EQ(back.height, 4);
  EXPECT_TRUE(back.data == image.data);
  std::ofstream(dir / "not.png") << "plain text";
  EXPECT_THROW(pss::io::loadRgbPng((dir / "not.png").string()), pss::IOError);
  EXPECT_THROW(pss::io::loadRgbPng((dir / "missing.png").string()), pss::IOError);
  fs::remove_all(dir);
}

TEST(ImageIo, Errors) {
  const fs::path dir = tempDir();
  EXPECT_THROW(pss::io::saveRgbPng((dir / "e.png").string(), pss::io::RgbImage()), pss::InvalidInputError);
  pss::io::RgbImage bad(2, 2);
  bad.data.pop_back();
  EXPECT_THROW(pss::io::saveRgbPng((dir / "b.png").string(), bad), pss::InvalidInputError);
  EXPECT_THROW(pss::io::saveRgbPng((dir / "missing" / "m.png").string(), pss::io::RgbImage(2, 2)), pss::IOError);
  EXPECT_THROW(pss::io::saveRgbPng(dir.string(), pss::io::RgbImage(2, 2)), pss::IOError);
  EXPECT_THROW(pss::io::RgbImage(0, 3), pss::InvalidInputError);
  EXPECT_TRUE(fs::is_empty(dir));
  fs::remove_all(dir);
}

}  // namespace
