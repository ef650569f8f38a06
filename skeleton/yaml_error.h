// What a yaml-cpp exception says, for an error message that names the file and line.
#pragma once

#include <yaml-cpp/exceptions.h>

#include <string>

namespace anyrig {

// yaml-cpp's own text, except where it misleads: it refuses collections nested more than
// 500 levels deep (bounded recursion) with the message "bad file".
std::string YamlErrorText(const YAML::Exception& e);

}  // namespace anyrig
