#include "render/manifest_caption.h"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include "skeleton/manifest.h"

namespace anyrig::render {
namespace {

// The font is ASCII: each non-ASCII code point of UTF-8 text becomes '?'.
std::string AsciiOnly(const std::string& text) {
  std::string out;
  for (unsigned char c : text) {
    if (c < 0x80) out += static_cast<char>(c);
    else if (c >= 0xC0) out += '?';  // lead byte; continuation bytes (0x80-0xBF) are dropped
  }
  return out;
}

}  // namespace

std::string CaptionFromManifest(const std::string& manifest_text,
                                const std::string& relative_path) {
  std::istringstream lines(manifest_text);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.find(relative_path) == std::string::npos) continue;  // cheap filter first
    // One line at a time: a malformed line elsewhere costs no other clip its title.
    auto entries = ParseManifest(line, "manifest");
    if (entries.ok() && entries->size() == 1 && (*entries)[0].file == relative_path &&
        !(*entries)[0].captions.empty()) {
      return AsciiOnly((*entries)[0].captions[0]);
    }
  }
  return "";
}

std::string FindManifestCaption(const std::string& bvh_path) {
  namespace fs = std::filesystem;
  std::error_code error;
  const fs::path file = fs::weakly_canonical(fs::absolute(bvh_path, error), error);
  if (error) return "";
  for (fs::path dir = file.parent_path(); !dir.empty(); dir = dir.parent_path()) {
    const fs::path manifest = dir / "manifest.jsonl";
    if (fs::is_regular_file(manifest, error)) {
      std::ifstream in(manifest);
      std::ostringstream text;
      text << in.rdbuf();
      return CaptionFromManifest(text.str(), file.lexically_relative(dir).generic_string());
    }
    if (dir == dir.parent_path()) break;
  }
  return "";
}

}  // namespace anyrig::render
