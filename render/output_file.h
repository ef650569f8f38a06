// Output files appear whole or not at all: data goes to a temporary file beside the target,
// which is renamed over it only once complete. Streams (ffmpeg) write to TemporaryPathFor and
// CommitTemporary; whole buffers go through skeleton/file_io.h.
#pragma once

#include <string>

#include "skeleton/file_io.h"  // WriteFileAtomically for whole buffers
#include "skeleton/status.h"

namespace anyrig::render {

// "<path>.<pid>.tmp" in the target's folder (same file system, so rename is atomic).
std::string TemporaryPathFor(const std::string& path);

// Renames `temporary` to `path`; on failure removes `temporary`.
Status CommitTemporary(const std::string& temporary, const std::string& path);

}  // namespace anyrig::render
