#include "render/png.h"

#include <zlib.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <vector>

#include "render/output_file.h"

namespace anyrig::render {
namespace {

void PutU32(std::string& out, std::uint32_t v) {
  out.push_back(static_cast<char>(v >> 24));
  out.push_back(static_cast<char>(v >> 16));
  out.push_back(static_cast<char>(v >> 8));
  out.push_back(static_cast<char>(v));
}

std::uint32_t GetU32(const std::string& s, size_t at) {
  return (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at])) << 24) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 1])) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 2])) << 8) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 3]));
}

void PutChunk(std::string& out, const char* type, const std::string& data) {
  PutU32(out, static_cast<std::uint32_t>(data.size()));
  const std::string body = std::string(type, 4) + data;
  out += body;
  PutU32(out, static_cast<std::uint32_t>(
                  crc32(0L, reinterpret_cast<const Bytef*>(body.data()), body.size())));
}

int PaethPredictor(int a, int b, int c) {
  const int p = a + b - c;
  const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

}  // namespace

std::string EncodePng(const Image& image) {
  // Filter type 1 (Sub) on every row: cheap, and it roughly halves the size of flat renders.
  const size_t stride = static_cast<size_t>(image.width) * 3;
  std::vector<unsigned char> raw((stride + 1) * image.height);
  for (int y = 0; y < image.height; ++y) {
    unsigned char* row = &raw[y * (stride + 1)];
    const std::uint8_t* src = &image.pixels[y * stride];
    row[0] = 1;
    for (size_t i = 0; i < stride; ++i) {
      row[1 + i] = static_cast<unsigned char>(src[i] - (i >= 3 ? src[i - 3] : 0));
    }
  }
  uLongf packed_size = compressBound(raw.size());
  std::string packed(packed_size, '\0');
  compress2(reinterpret_cast<Bytef*>(&packed[0]), &packed_size, raw.data(), raw.size(), 6);
  packed.resize(packed_size);

  std::string out("\x89PNG\r\n\x1a\n", 8);
  std::string header;
  PutU32(header, image.width);
  PutU32(header, image.height);
  header +=
      std::string("\x08\x02\x00\x00\x00", 5);  // 8 bits, RGB, deflate, no filter, no interlace
  PutChunk(out, "IHDR", header);
  PutChunk(out, "IDAT", packed);
  PutChunk(out, "IEND", "");
  return out;
}

Status WritePngFile(const std::string& path, const Image& image) {
  return WriteFileAtomically(path, EncodePng(image));
}

Result<Image> DecodePng(const std::string& bytes, const std::string& name) {
  auto fail = [&name](const std::string& why) { return Status::Error(name + ": " + why); };
  if (bytes.size() < 8 || bytes.compare(0, 8, std::string("\x89PNG\r\n\x1a\n", 8)) != 0) {
    return fail("not a PNG file (bad signature)");
  }
  size_t at = 8;
  int width = 0, height = 0, bit_depth = 0, color_type = -1, interlace = 0;
  std::string idat, palette, transparency;
  bool ended = false;
  while (!ended) {
    if (at + 12 > bytes.size()) return fail("truncated chunk at byte " + std::to_string(at));
    const std::uint32_t length = GetU32(bytes, at);
    const std::string type = bytes.substr(at + 4, 4);
    if (length > bytes.size() - at - 12) return fail("chunk " + type + " runs past the end");
    const std::string data = bytes.substr(at + 8, length);
    at += 12 + length;
    if (type == "IHDR") {
      if (length != 13) return fail("IHDR of " + std::to_string(length) + " bytes");
      width = static_cast<int>(GetU32(data, 0));
      height = static_cast<int>(GetU32(data, 4));
      bit_depth = static_cast<unsigned char>(data[8]);
      color_type = static_cast<unsigned char>(data[9]);
      interlace = static_cast<unsigned char>(data[12]);
    } else if (type == "PLTE") {
      palette = data;
    } else if (type == "tRNS") {
      transparency = data;
    } else if (type == "IDAT") {
      idat += data;
    } else if (type == "IEND") {
      ended = true;
    }
  }
  if (width <= 0 || height <= 0 || width > 32768 || height > 32768) {
    return fail("bad size " + std::to_string(width) + "x" + std::to_string(height));
  }
  if (bit_depth != 8 || interlace != 0) {
    return fail("only 8-bit, non-interlaced PNG is read (bit depth " + std::to_string(bit_depth) +
                ", interlace " + std::to_string(interlace) + ")");
  }
  int channels = 0;
  switch (color_type) {
    case 0:
      channels = 1;
      break;
    case 2:
      channels = 3;
      break;
    case 3:
      channels = 1;
      break;
    case 4:
      channels = 2;
      break;
    case 6:
      channels = 4;
      break;
    default:
      return fail("unknown colour type " + std::to_string(color_type));
  }
  const size_t stride = static_cast<size_t>(width) * channels;
  std::vector<unsigned char> raw((stride + 1) * height);
  uLongf raw_size = raw.size();
  if (uncompress(raw.data(), &raw_size, reinterpret_cast<const Bytef*>(idat.data()), idat.size()) !=
          Z_OK ||
      raw_size != raw.size()) {
    return fail("image data does not inflate to " + std::to_string(raw.size()) + " bytes");
  }
  std::vector<unsigned char> prev(stride, 0), cur(stride);
  Image image(width, height, Rgb{255, 255, 255});
  for (int y = 0; y < height; ++y) {
    const unsigned char* row = &raw[y * (stride + 1)];
    const int filter = row[0];
    for (size_t i = 0; i < stride; ++i) {
      const int a = i >= static_cast<size_t>(channels) ? cur[i - channels] : 0;
      const int b = prev[i];
      const int c = i >= static_cast<size_t>(channels) ? prev[i - channels] : 0;
      int predicted = 0;
      switch (filter) {
        case 0:
          predicted = 0;
          break;
        case 1:
          predicted = a;
          break;
        case 2:
          predicted = b;
          break;
        case 3:
          predicted = (a + b) / 2;
          break;
        case 4:
          predicted = PaethPredictor(a, b, c);
          break;
        default:
          return fail("row " + std::to_string(y) + " has unknown filter " + std::to_string(filter));
      }
      cur[i] = static_cast<unsigned char>(row[1 + i] + predicted);
    }
    for (int x = 0; x < width; ++x) {
      const unsigned char* p = &cur[static_cast<size_t>(x) * channels];
      int r, g, b, alpha = 255;
      if (color_type == 3) {
        if (static_cast<size_t>(p[0]) * 3 + 2 >= palette.size())
          return fail("palette index out of range");
        r = static_cast<unsigned char>(palette[p[0] * 3]);
        g = static_cast<unsigned char>(palette[p[0] * 3 + 1]);
        b = static_cast<unsigned char>(palette[p[0] * 3 + 2]);
        if (p[0] < transparency.size()) alpha = static_cast<unsigned char>(transparency[p[0]]);
      } else if (channels <= 2) {
        r = g = b = p[0];
        if (channels == 2) alpha = p[1];
      } else {
        r = p[0];
        g = p[1];
        b = p[2];
        if (channels == 4) alpha = p[3];
      }
      image.Blend(x, y,
                  Rgb{static_cast<std::uint8_t>(r), static_cast<std::uint8_t>(g),
                      static_cast<std::uint8_t>(b)},
                  alpha / 255.0);
    }
    prev.swap(cur);
  }
  return image;
}

Result<Image> ReadPngFile(const std::string& path) {
  Result<std::string> bytes = ReadWholeFile(path);
  if (!bytes.ok()) return bytes.status();
  return DecodePng(*bytes, path);
}

}  // namespace anyrig::render
