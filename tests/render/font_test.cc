#include "render/font.h"

#include <gtest/gtest.h>

namespace anyrig::render {
namespace {

TEST(FontTest, EveryPrintableGlyphHasInk) {
  for (char c = 33; c < 127; ++c) {
    const unsigned char* rows = GlyphRows(c);
    int ink = 0;
    for (int r = 0; r < kGlyphHeight; ++r) {
      EXPECT_EQ(rows[r] & ~0x1F, 0) << "glyph '" << c << "' is wider than 5 columns";
      ink += rows[r] != 0;
    }
    EXPECT_GT(ink, 0) << "glyph '" << c << "' is empty";
  }
  EXPECT_EQ(GlyphRows('\x01'), GlyphRows('?'));
  EXPECT_EQ(GlyphRows(static_cast<char>(200)), GlyphRows('?'));
}

TEST(FontTest, GlyphsAreDistinct) {
  for (char a = 33; a < 127; ++a) {
    for (char b = a + 1; b < 127; ++b) {
      bool same = true;
      for (int r = 0; r < kGlyphHeight; ++r) same = same && GlyphRows(a)[r] == GlyphRows(b)[r];
      EXPECT_FALSE(same) << "'" << a << "' and '" << b << "' look the same";
    }
  }
}

TEST(FontTest, WidthDrawAndFit) {
  EXPECT_EQ(TextWidth("", 1), 0);
  EXPECT_EQ(TextWidth("ab", 1), 11);
  EXPECT_EQ(TextWidth("ab", 3), 33);
  Image image(40, 12, Rgb{255, 255, 255});
  DrawText(image, 1, 1, "Hi", 1, Rgb{0, 0, 0});
  EXPECT_EQ(image.At(1, 1).r, 0);    // top-left of 'H'
  EXPECT_EQ(image.At(3, 1).r, 255);  // the gap inside 'H'
  EXPECT_EQ(image.At(30, 5).r, 255);
  EXPECT_EQ(FitText("short", 1, 100), "short");
  const std::string cut = FitText("a rather long caption for a small panel", 1, 60);
  EXPECT_LE(TextWidth(cut, 1), 60);
  EXPECT_EQ(cut.substr(cut.size() - 3), "...");
}

}  // namespace
}  // namespace anyrig::render
