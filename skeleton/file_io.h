// Whole-file reads and atomic writes: every file anyrig writes appears whole or not at all.
#pragma once

#include <string>

#include "skeleton/status.h"

namespace anyrig {

// The file's bytes; "PATH: cannot open: REASON" when it cannot be read.
Result<std::string> ReadWholeFile(const std::string& path);

// Writes `data` to a fresh temporary file beside `path` and renames it over `path` only once
// complete (same folder, so the rename is atomic); on any failure nothing is left behind and
// the error names the path and the reason.
Status WriteFileAtomically(const std::string& path, const std::string& data);

}  // namespace anyrig
