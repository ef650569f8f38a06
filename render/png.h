// PNG files for Image: writing (8-bit RGB, zlib) and reading the common 8-bit kinds
// (greyscale, RGB, RGBA, grey+alpha, palette; not interlaced), enough to check screenshots.
#pragma once

#include <string>

#include "render/image.h"
#include "skeleton/status.h"

namespace anyrig::render {

std::string EncodePng(const Image& image);
// Writes to a temporary file beside `path` and renames it: no half-written file on failure.
Status WritePngFile(const std::string& path, const Image& image);

// `name` is used in error messages. Alpha is composited over white.
Result<Image> DecodePng(const std::string& bytes, const std::string& name);
Result<Image> ReadPngFile(const std::string& path);

}  // namespace anyrig::render
