// The clip manifest of a motion corpus (manifest.jsonl: one JSON object a line with "file",
// "source", "species", "family", "skeleton", "captions", "split" and optional "segments"), as
// the shared data set and any user corpus in its format provide it. Lines are read with
// nlohmann-json; errors name the file, the line and the key.
#pragma once

#include <string>
#include <vector>

#include "skeleton/status.h"

namespace anyrig {

// A caption that covers only part of a clip (the manifest's optional "segments").
struct CaptionSegment {
  double start_s = 0, end_s = 0;  // seconds of the clip
  std::vector<std::string> captions;
};

struct ManifestEntry {
  std::string file;  // relative to the manifest's folder
  std::string source, species, family, skeleton, split;
  std::vector<std::string> captions;
  std::vector<CaptionSegment> segments;
  int line = 0;  // 1-based line in the manifest
};

// Reads every entry; an error names the file, the line and what was expected. Unknown keys are
// kept out (a manifest may carry more than anyrig needs); "file" is required.
Result<std::vector<ManifestEntry>> ReadManifest(const std::string& path);
Result<std::vector<ManifestEntry>> ParseManifest(const std::string& text, const std::string& name);

// Where an entry's clip is: its "file" as given when absolute, else in the folder of the
// manifest at `manifest_path`.
std::string ManifestClipPath(const std::string& manifest_path, const ManifestEntry& entry);

}  // namespace anyrig
