// Output files appear whole or not at all: data goes to a temporary file beside the target,
// which is renamed over it only once complete.
#pragma once

#include <string>

#include "skeleton/status.h"

namespace anyrig::render {

// "<path>.<pid>.tmp" in the target's folder (same file system, so rename is atomic).
std::string TemporaryPathFor(const std::string& path);

Status WriteFileAtomically(const std::string& path, const std::string& data);

// Renames `temporary` to `path`; on failure removes `temporary`.
Status CommitTemporary(const std::string& temporary, const std::string& path);

}  // namespace anyrig::render
