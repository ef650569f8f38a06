#include "render/png.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace anyrig::render {
namespace {

Image Pattern() {
  Image image(37, 23, Rgb{10, 20, 30});
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      image.Blend(
          x, y, Rgb{static_cast<std::uint8_t>(x * 7), static_cast<std::uint8_t>(y * 11), 200}, 1.0);
    }
  }
  return image;
}

TEST(PngTest, EncodeDecodeRoundTrip) {
  const Image image = Pattern();
  const std::string bytes = EncodePng(image);
  ASSERT_EQ(bytes.substr(1, 3), "PNG");
  auto decoded = DecodePng(bytes, "pattern");
  ASSERT_TRUE(decoded.ok()) << decoded.status().message();
  EXPECT_EQ(decoded->width, 37);
  EXPECT_EQ(decoded->height, 23);
  EXPECT_EQ(decoded->pixels, image.pixels);
}

TEST(PngTest, BadInputsGiveErrors) {
  EXPECT_FALSE(DecodePng("not a png", "x").ok());
  std::string bytes = EncodePng(Pattern());
  auto truncated = DecodePng(bytes.substr(0, bytes.size() / 2), "half.png");
  ASSERT_FALSE(truncated.ok());
  EXPECT_NE(truncated.status().message().find("half.png"), std::string::npos);
  bytes[bytes.size() / 2] ^= 0x55;  // corrupt the compressed data
  EXPECT_FALSE(DecodePng(bytes, "corrupt").ok());
  EXPECT_FALSE(ReadPngFile("/nonexistent/file.png").ok());
}

TEST(PngTest, WriteIsAtomic) {
  const std::string dir = ::testing::TempDir() + "/png_test";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/a.png";
  ASSERT_TRUE(WritePngFile(path, Pattern()).ok());
  auto read = ReadPngFile(path);
  ASSERT_TRUE(read.ok());
  EXPECT_EQ(read->pixels, Pattern().pixels);
  EXPECT_FALSE(WritePngFile(dir + "/missing/b.png", Pattern()).ok());
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);  // no temporary left behind
}

}  // namespace
}  // namespace anyrig::render
