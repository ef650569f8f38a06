#include "app/render/manifest_caption.h"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

namespace anyrig::render {
namespace {

// Reads the JSON string starting at text[at] == '"'; returns false on a malformed string.
bool ReadJsonString(const std::string& text, size_t& at, std::string* out) {
  if (at >= text.size() || text[at] != '"') return false;
  out->clear();
  for (++at; at < text.size(); ++at) {
    const char c = text[at];
    if (c == '"') {
      ++at;
      return true;
    }
    if (c != '\\') {
      out->push_back(c);
      continue;
    }
    if (++at >= text.size()) return false;
    switch (text[at]) {
      case 'n':
        out->push_back('\n');
        break;
      case 't':
        out->push_back('\t');
        break;
      case 'u': {
        // Captions are English; a non-ASCII code point becomes '?' (the font is ASCII).
        if (at + 4 >= text.size()) return false;
        const int code = std::stoi(text.substr(at + 1, 4), nullptr, 16);
        out->push_back(code < 128 ? static_cast<char>(code) : '?');
        at += 4;
        break;
      }
      default:
        out->push_back(text[at]);  // \" \\ \/ and the rest literally
    }
  }
  return false;
}

void SkipSpace(const std::string& text, size_t& at) {
  while (at < text.size() && (text[at] == ' ' || text[at] == '\t')) ++at;
}

// The value of the top-level key `key` of one JSON object line: a string, or for a list of
// strings its first element.
bool FindStringValue(const std::string& line, const std::string& key, std::string* out) {
  const std::string quoted = "\"" + key + "\"";
  for (size_t at = line.find(quoted); at != std::string::npos; at = line.find(quoted, at + 1)) {
    size_t p = at + quoted.size();
    SkipSpace(line, p);
    if (p >= line.size() || line[p] != ':') continue;
    ++p;
    SkipSpace(line, p);
    if (p < line.size() && line[p] == '[') {
      ++p;
      SkipSpace(line, p);
    }
    return ReadJsonString(line, p, out);
  }
  return false;
}

}  // namespace

std::string CaptionFromManifest(const std::string& manifest_text,
                                const std::string& relative_path) {
  std::istringstream lines(manifest_text);
  std::string line, file, caption;
  while (std::getline(lines, line)) {
    if (line.find(relative_path) == std::string::npos) continue;  // cheap filter first
    if (FindStringValue(line, "file", &file) && file == relative_path &&
        FindStringValue(line, "captions", &caption)) {
      return caption;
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
