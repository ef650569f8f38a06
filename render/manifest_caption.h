// Captions of clips of the shared data set: a BVH file under a folder that holds a
// manifest.jsonl (one JSON object a line, "file" relative to that folder, "captions" a list)
// gets its first caption as the render title.
#pragma once

#include <string>

namespace anyrig::render {

// The first caption of `bvh_path` in the nearest manifest.jsonl of its folder or a parent
// folder; empty when there is none or the file is not listed.
std::string FindManifestCaption(const std::string& bvh_path);

// The first caption of the line of `manifest_text` whose "file" is `relative_path`; empty if none.
std::string CaptionFromManifest(const std::string& manifest_text, const std::string& relative_path);

}  // namespace anyrig::render
