#include "render/image.h"

#include <gtest/gtest.h>

namespace anyrig::render {
namespace {

const Rgb kWhite{255, 255, 255};
const Rgb kBlack{0, 0, 0};

int CountDark(const Image& image, int threshold = 128) {
  int n = 0;
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) n += image.At(x, y).r < threshold;
  }
  return n;
}

TEST(ImageTest, FillAndBlend) {
  Image image(4, 3, kWhite);
  EXPECT_EQ(image.pixels.size(), 4u * 3u * 3u);
  image.Blend(1, 1, kBlack, 0.5);
  EXPECT_NEAR(image.At(1, 1).r, 128, 1);
  image.Blend(-1, 0, kBlack, 1.0);  // outside: ignored
  image.Blend(4, 3, kBlack, 1.0);
  EXPECT_EQ(image.At(0, 0).r, 255);
}

TEST(ImageTest, SegmentCoversItsLineOnly) {
  Image image(100, 100, kWhite);
  DrawSegment(image, 10, 50, 90, 50, 2.0, kBlack);
  EXPECT_LT(image.At(50, 50).r, 10);
  EXPECT_LT(image.At(50, 51).r, 10);
  EXPECT_EQ(image.At(50, 40).r, 255);
  EXPECT_EQ(image.At(95, 50).r, 255);
  // About length x width pixels, plus the round caps.
  EXPECT_NEAR(CountDark(image), 80 * 4 + 12, 20);
}

TEST(ImageTest, DiagonalSegmentIsAntiAliased) {
  Image image(64, 64, kWhite);
  DrawSegment(image, 5.3, 7.1, 58.7, 55.2, 1.0, kBlack);
  int partial = 0;
  for (int y = 0; y < 64; ++y) {
    for (int x = 0; x < 64; ++x) {
      const int v = image.At(x, y).r;
      partial += v > 20 && v < 235;
    }
  }
  EXPECT_GT(partial, 40);  // soft edges along the whole length
  EXPECT_LT(image.At(32, 30).r + image.At(31, 31).r + image.At(32, 31).r, 3 * 200);
}

TEST(ImageTest, OffImageAndDegenerateShapesAreSafe) {
  Image image(20, 20, kWhite);
  DrawSegment(image, -1000, -1000, -900, -900, 3, kBlack);
  DrawSegment(image, 1e9, 5, 2e9, 5, 3, kBlack);
  FillDisc(image, -50, -50, 10, kBlack);
  FillRect(image, 30, 30, 40, 40, kBlack);
  EXPECT_EQ(CountDark(image), 0);
  DrawSegment(image, 10, 10, 10, 10, 3, kBlack);  // zero length: a disc
  EXPECT_GT(CountDark(image), 20);
  DrawSegment(image, 0.0 / 0.0, 1, 2, 3, 1, kBlack);  // NaN: nothing, no crash
}

TEST(ImageTest, DiscAreaAndPaste) {
  Image image(60, 60, kWhite);
  FillDisc(image, 30, 30, 10, kBlack);
  EXPECT_NEAR(CountDark(image), 3.14159 * 100, 15);
  Image big(80, 80, kWhite);
  big.Paste(image, 40, 40);  // clipped to the bottom-right corner
  EXPECT_LT(big.At(70, 70).r, 10);
  EXPECT_EQ(big.At(20, 20).r, 255);
  EXPECT_EQ(Mix(kBlack, kWhite, 0.5).g, 128);
}

}  // namespace
}  // namespace anyrig::render
