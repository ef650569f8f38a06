// Text taken from a file, made safe to quote in an error message: a binary or hostile file
// must never write raw bytes (terminal escapes, invalid UTF-8) to the user's terminal.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace anyrig {

// Printable ASCII and well-formed UTF-8 are kept; every other byte (controls, DEL, stray or
// truncated UTF-8) becomes \xNN. At most `max_bytes` of the input, then "...".
std::string EscapeForMessage(std::string_view text, size_t max_bytes = 60);

}  // namespace anyrig
