#include "render/image.h"

#include <algorithm>
#include <cmath>

namespace anyrig::render {

Image::Image(int w, int h, Rgb fill) : width(w), height(h), pixels(static_cast<size_t>(w) * h * 3) {
  Fill(fill);
}

Rgb Image::At(int x, int y) const {
  const size_t i = (static_cast<size_t>(y) * width + x) * 3;
  return Rgb{pixels[i], pixels[i + 1], pixels[i + 2]};
}

void Image::Fill(Rgb color) {
  for (size_t i = 0; i + 2 < pixels.size(); i += 3) {
    pixels[i] = color.r;
    pixels[i + 1] = color.g;
    pixels[i + 2] = color.b;
  }
}

void Image::Blend(int x, int y, Rgb color, double alpha) {
  if (x < 0 || y < 0 || x >= width || y >= height || alpha <= 0.0) return;
  if (alpha > 1.0) alpha = 1.0;
  std::uint8_t* p = &pixels[(static_cast<size_t>(y) * width + x) * 3];
  const double keep = 1.0 - alpha;
  p[0] = static_cast<std::uint8_t>(std::lround(p[0] * keep + color.r * alpha));
  p[1] = static_cast<std::uint8_t>(std::lround(p[1] * keep + color.g * alpha));
  p[2] = static_cast<std::uint8_t>(std::lround(p[2] * keep + color.b * alpha));
}

void Image::Paste(const Image& source, int x, int y) {
  for (int sy = 0; sy < source.height; ++sy) {
    const int ty = y + sy;
    if (ty < 0 || ty >= height) continue;
    for (int sx = 0; sx < source.width; ++sx) {
      const int tx = x + sx;
      if (tx < 0 || tx >= width) continue;
      const size_t si = (static_cast<size_t>(sy) * source.width + sx) * 3;
      const size_t ti = (static_cast<size_t>(ty) * width + tx) * 3;
      std::copy(&source.pixels[si], &source.pixels[si] + 3, &pixels[ti]);
    }
  }
}

Rgb Mix(Rgb a, Rgb b, double t) {
  t = std::clamp(t, 0.0, 1.0);
  auto mix = [t](int x, int y) { return static_cast<std::uint8_t>(std::lround(x + (y - x) * t)); };
  return Rgb{mix(a.r, b.r), mix(a.g, b.g), mix(a.b, b.b)};
}

void DrawSegment(Image& image, double ax, double ay, double bx, double by, double radius, Rgb color,
                 double alpha) {
  if (!std::isfinite(ax) || !std::isfinite(ay) || !std::isfinite(bx) || !std::isfinite(by)) return;
  const double dx = bx - ax, dy = by - ay;
  const double length = std::sqrt(dx * dx + dy * dy);
  if (length < 1e-9) {
    FillDisc(image, ax, ay, radius, color, alpha);
    return;
  }
  const double edge = radius + 0.5;  // coverage falls from 1 to 0 over [radius - 0.5, radius + 0.5]
  const double ux = dx / length, uy = dy / length;
  const int x_lo = std::max(0, static_cast<int>(std::floor(std::min(ax, bx) - edge)));
  const int x_hi = std::min(image.width - 1, static_cast<int>(std::ceil(std::max(ax, bx) + edge)));
  const int y_lo = std::max(0, static_cast<int>(std::floor(std::min(ay, by) - edge)));
  const int y_hi = std::min(image.height - 1, static_cast<int>(std::ceil(std::max(ay, by) + edge)));
  for (int y = y_lo; y <= y_hi; ++y) {
    const double py = y + 0.5;
    // Pixels of this row within `edge` of the infinite line: a span, so long thin lines cost
    // only their own pixels rather than their bounding box.
    int span_lo = x_lo, span_hi = x_hi;
    if (std::abs(uy) > 1e-9) {
      const double base = ax + (py - ay) * ux / uy;
      const double half = edge / std::abs(uy);
      span_lo = std::max(x_lo, static_cast<int>(std::floor(base - half - 0.5)));
      span_hi = std::min(x_hi, static_cast<int>(std::ceil(base + half - 0.5)));
    } else if (std::abs(py - ay) > edge) {
      continue;
    }
    for (int x = span_lo; x <= span_hi; ++x) {
      const double px = x + 0.5;
      const double along = std::clamp((px - ax) * ux + (py - ay) * uy, 0.0, length);
      const double cx = ax + ux * along - px, cy = ay + uy * along - py;
      const double coverage = edge - std::sqrt(cx * cx + cy * cy);
      if (coverage > 0.0) image.Blend(x, y, color, alpha * std::min(coverage, 1.0));
    }
  }
}

void FillDisc(Image& image, double cx, double cy, double radius, Rgb color, double alpha) {
  if (!std::isfinite(cx) || !std::isfinite(cy)) return;
  const double edge = radius + 0.5;
  const int y_lo = std::max(0, static_cast<int>(std::floor(cy - edge)));
  const int y_hi = std::min(image.height - 1, static_cast<int>(std::ceil(cy + edge)));
  const int x_lo = std::max(0, static_cast<int>(std::floor(cx - edge)));
  const int x_hi = std::min(image.width - 1, static_cast<int>(std::ceil(cx + edge)));
  for (int y = y_lo; y <= y_hi; ++y) {
    for (int x = x_lo; x <= x_hi; ++x) {
      const double ddx = x + 0.5 - cx, ddy = y + 0.5 - cy;
      const double coverage = edge - std::sqrt(ddx * ddx + ddy * ddy);
      if (coverage > 0.0) image.Blend(x, y, color, alpha * std::min(coverage, 1.0));
    }
  }
}

void FillRect(Image& image, int x0, int y0, int x1, int y1, Rgb color, double alpha) {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, image.width);
  y1 = std::min(y1, image.height);
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) image.Blend(x, y, color, alpha);
  }
}

}  // namespace anyrig::render
