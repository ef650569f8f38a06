// Strict YAML configs as a table of fields: one (section, key, pointer) row per setting, which
// parsing and printing share. Unknown sections or keys are errors naming file:line and the
// dotted path; the printed YAML reads back to the same values. The tokenizer's and the
// generator's configs are both tables of this kind.
#pragma once

#include <string>
#include <variant>
#include <vector>

#include "skeleton/status.h"

namespace anyrig::tokenizer {

struct ConfigField {
  std::string section;  // "" for top-level keys
  std::string key;
  std::variant<int*, double*, bool*, std::string*> value;
};

// Reads `yaml` (named `source` in messages) into the fields' targets.
Status ParseConfigFields(const std::string& yaml, const std::string& source,
                         const std::vector<ConfigField>& fields);

// Every field, sections in table order; strings quoted, doubles at full precision.
std::string ConfigFieldsToYaml(const std::vector<ConfigField>& fields);

}  // namespace anyrig::tokenizer
