// An RGB raster and the few drawing primitives the stick-figure renderer needs: anti-aliased
// thick segments (capsules), discs and rectangles, alpha-blended over what is there.
#pragma once

#include <cstdint>
#include <vector>

namespace anyrig::render {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};

// Row-major, top row first, 3 bytes a pixel: pixels[(y * width + x) * 3 + c].
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;  // [height, width, 3]

  Image() = default;
  Image(int w, int h, Rgb fill);
  Rgb At(int x, int y) const;
  void Fill(Rgb color);
  // Blends `color` over pixel (x, y) with opacity `alpha` in [0, 1]; outside the image: nothing.
  void Blend(int x, int y, Rgb color, double alpha);
  // Copies `source` with its top-left corner at (x, y), clipped to this image.
  void Paste(const Image& source, int x, int y);
};

// Mixes a and b: t = 0 gives a, t = 1 gives b.
Rgb Mix(Rgb a, Rgb b, double t);

// A segment of half-width `radius` pixels with round caps, from (ax, ay) to (bx, by) in pixel
// coordinates (pixel centres at +0.5). Coverage is anti-aliased over one pixel at the edge.
void DrawSegment(Image& image, double ax, double ay, double bx, double by, double radius, Rgb color,
                 double alpha = 1.0);
void FillDisc(Image& image, double cx, double cy, double radius, Rgb color, double alpha = 1.0);
// Axis-aligned rectangle [x0, x1) x [y0, y1), clipped.
void FillRect(Image& image, int x0, int y0, int x1, int y1, Rgb color, double alpha = 1.0);

}  // namespace anyrig::render
