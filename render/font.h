// A built-in 5x7 bitmap font (printable ASCII) for titles, labels and the frame counter, so
// rendering needs no font files. Glyph cells are 6x9 units (one column and two rows of spacing).
#pragma once

#include <string>

#include "render/image.h"

namespace anyrig::render {

constexpr int kGlyphWidth = 5;
constexpr int kGlyphHeight = 7;
constexpr int kCellWidth = 6;
constexpr int kCellHeight = 9;

// Rows of one glyph, top first; bit 4 is the leftmost column. Characters outside 32..126 map
// to '?'.
const unsigned char* GlyphRows(char c);

// Width in pixels of `text` drawn at integer `scale`.
int TextWidth(const std::string& text, int scale);

// Draws `text` with its top-left corner at (x, y), each font unit a scale x scale block.
void DrawText(Image& image, int x, int y, const std::string& text, int scale, Rgb color,
              double alpha = 1.0);

// Cuts `text` to at most `max_width` pixels at `scale`, ending it with "..." when cut.
std::string FitText(const std::string& text, int scale, int max_width);

}  // namespace anyrig::render
