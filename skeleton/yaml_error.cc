#include "skeleton/yaml_error.h"

#include <yaml-cpp/depthguard.h>

namespace anyrig {

std::string YamlErrorText(const YAML::Exception& e) {
  if (dynamic_cast<const YAML::DeepRecursion*>(&e) != nullptr) {
    return "collections nested more than 500 levels deep";
  }
  return e.msg;
}

}  // namespace anyrig
