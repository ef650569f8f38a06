#include "skeleton/manifest.h"

#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "skeleton/escape.h"
#include "skeleton/file_io.h"

namespace anyrig {
namespace {

using nlohmann::json;

Status StringList(const json& value, const std::string& where, const std::string& key,
                  std::vector<std::string>* out) {
  if (!value.is_array()) return Status::Error(where + ": key \"" + key + "\": expected a list of strings");
  for (const json& item : value) {
    if (!item.is_string()) {
      return Status::Error(where + ": key \"" + key + "\": expected a list of strings, found " +
                           std::string(item.type_name()));
    }
    out->push_back(item.get<std::string>());
  }
  return Status::Ok();
}

Status Segments(const json& value, const std::string& where, std::vector<CaptionSegment>* out) {
  if (!value.is_array()) return Status::Error(where + ": key \"segments\": expected a list of objects");
  for (size_t i = 0; i < value.size(); ++i) {
    const json& s = value[i];
    const std::string key = "segments[" + std::to_string(i) + "]";
    if (!s.is_object() || !s.contains("start_s") || !s.contains("end_s") ||
        !s["start_s"].is_number() || !s["end_s"].is_number()) {
      return Status::Error(where + ": key \"" + key + "\": expected {\"start_s\": S, \"end_s\": S, \"captions\": [...]}");
    }
    CaptionSegment segment;
    segment.start_s = s["start_s"].get<double>();
    segment.end_s = s["end_s"].get<double>();
    if (!(segment.start_s >= 0 && segment.end_s > segment.start_s && std::isfinite(segment.end_s))) {
      return Status::Error(where + ": key \"" + key + "\": needs 0 <= start_s < end_s");
    }
    if (s.contains("captions")) {
      if (Status st = StringList(s["captions"], where, key + ".captions", &segment.captions); !st.ok()) return st;
    }
    out->push_back(std::move(segment));
  }
  return Status::Ok();
}

// One manifest line: an object whose string fields anyrig uses; other keys are left out.
Status ParseLine(const std::string& line, const std::string& where, ManifestEntry* entry) {
  json j;
  try {
    j = json::parse(line);
  } catch (const json::parse_error& e) {
    // nlohmann's message: "[json.exception...] parse error at line 1, column N: WHAT; last
    // read: '...'"; WHAT only, cut short (a line can be 100 MB of garbage).
    std::string what = e.what();
    const size_t column = what.find("column ");
    const size_t colon = column == std::string::npos ? column : what.find(": ", column);
    if (colon != std::string::npos) what = what.substr(colon + 2);
    return Status::Error(where + ": column " + std::to_string(e.byte) + ": " +
                         EscapeForMessage(what, 160));
  }
  if (!j.is_object()) return Status::Error(where + ": expected '{' (one JSON object a line)");
  for (const auto& [key, value] : j.items()) {
    std::string* target = key == "file"       ? &entry->file
                          : key == "source"   ? &entry->source
                          : key == "species"  ? &entry->species
                          : key == "family"   ? &entry->family
                          : key == "skeleton" ? &entry->skeleton
                          : key == "split"    ? &entry->split
                                              : nullptr;
    if (key == "captions") {
      if (Status st = StringList(value, where, key, &entry->captions); !st.ok()) return st;
    } else if (key == "segments") {
      if (Status st = Segments(value, where, &entry->segments); !st.ok()) return st;
    } else if (target != nullptr) {
      if (!value.is_string()) {
        return Status::Error(where + ": key \"" + key + "\": expected a string, found " +
                             std::string(value.type_name()));
      }
      *target = value.get<std::string>();
    }
  }
  return Status::Ok();
}

}  // namespace

Result<std::vector<ManifestEntry>> ParseManifest(const std::string& text,
                                                 const std::string& name) {
  std::vector<ManifestEntry> entries;
  std::istringstream in(text);
  int number = 0;
  for (std::string line; std::getline(in, line);) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    ManifestEntry entry;
    entry.line = number;
    const std::string where = name + ":" + std::to_string(number);
    if (Status st = ParseLine(line, where, &entry); !st.ok()) return st;
    if (entry.file.empty()) return Status::Error(where + ": missing \"file\"");
    entries.push_back(std::move(entry));
  }
  return entries;
}

Result<std::vector<ManifestEntry>> ReadManifest(const std::string& path) {
  Result<std::string> text = ReadWholeFile(path);
  if (!text.ok()) return text.status();
  return ParseManifest(*text, path);
}

std::string ManifestClipPath(const std::string& manifest_path, const ManifestEntry& entry) {
  if (!entry.file.empty() && entry.file[0] == '/') return entry.file;
  const size_t slash = manifest_path.rfind('/');
  return (slash == std::string::npos ? "." : manifest_path.substr(0, slash)) + "/" + entry.file;
}

}  // namespace anyrig
