#include "tokenizer/config_fields.h"

#include "skeleton/escape.h"
#include "skeleton/yaml_error.h"

#include <yaml-cpp/yaml.h>

#include <set>
#include <sstream>

namespace anyrig::tokenizer {
namespace {

Status ReadField(const YAML::Node& node, const ConfigField& f, const std::string& where) {
  try {
    if (!node.IsScalar()) return Status::Error(where + ": expected a scalar");
    if (auto* p = std::get_if<int*>(&f.value)) {
      **p = node.as<int>();
    } else if (auto* p = std::get_if<double*>(&f.value)) {
      **p = node.as<double>();
    } else if (auto* p = std::get_if<bool*>(&f.value)) {
      **p = node.as<bool>();
    } else {
      *std::get<std::string*>(f.value) = node.as<std::string>();
    }
  } catch (const YAML::Exception&) {
    return Status::Error(where + ": '" + EscapeForMessage(node.Scalar()) + "' is not of the expected type");
  }
  return Status::Ok();
}

std::string Number(double v) {
  std::ostringstream out;
  out.precision(17);
  out << v;
  std::string s = out.str();
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

}  // namespace

Status ParseConfigFields(const std::string& yaml, const std::string& source,
                         const std::vector<ConfigField>& fields) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    return Status::Error(source + ": line " + std::to_string(e.mark.line + 1) + ": " + YamlErrorText(e));
  }
  if (!root.IsMap()) return Status::Error(source + ": expected a mapping of config sections");
  std::set<std::string> sections;
  for (const ConfigField& f : fields) {
    if (!f.section.empty()) sections.insert(f.section);
  }
  // yaml-cpp throws on what a config never holds (a mapping as a key, ...): an error that
  // names the file and line, never an exception out of here.
  try {
    for (const auto& kv : root) {
      const std::string key = EscapeForMessage(kv.first.as<std::string>());
      const int line = kv.first.Mark().line + 1;
      const std::string where = source + ":" + std::to_string(line) + ": " + key;
      if (sections.count(key)) {
        if (!kv.second.IsMap()) return Status::Error(where + ": expected a mapping");
        for (const auto& inner : kv.second) {
          const std::string sub = EscapeForMessage(inner.first.as<std::string>());
          const std::string sub_where =
              source + ":" + std::to_string(inner.first.Mark().line + 1) + ": " + key + "." + sub;
          const ConfigField* found = nullptr;
          for (const ConfigField& f : fields) {
            if (f.section == key && f.key == sub) found = &f;
          }
          if (found == nullptr) return Status::Error(sub_where + ": unknown key");
          Status s = ReadField(inner.second, *found, sub_where);
          if (!s.ok()) return s;
        }
        continue;
      }
      const ConfigField* found = nullptr;
      for (const ConfigField& f : fields) {
        if (f.section.empty() && f.key == key) found = &f;
      }
      if (found == nullptr) return Status::Error(where + ": unknown key");
      Status s = ReadField(kv.second, *found, where);
      if (!s.ok()) return s;
    }
  } catch (const YAML::Exception& e) {
    return Status::Error(source + ": line " + std::to_string(e.mark.line + 1) +
                         ": keys must be plain names (" + YamlErrorText(e) + ")");
  }
  return Status::Ok();
}

std::string ConfigFieldsToYaml(const std::vector<ConfigField>& fields) {
  std::ostringstream out;
  std::string section = "#";
  for (const ConfigField& f : fields) {
    if (f.section != section) {
      section = f.section;
      if (!section.empty()) out << section << ":\n";
    }
    out << (section.empty() ? "" : "  ") << f.key << ": ";
    if (auto* p = std::get_if<int*>(&f.value)) {
      out << **p;
    } else if (auto* p = std::get_if<double*>(&f.value)) {
      out << Number(**p);
    } else if (auto* p = std::get_if<bool*>(&f.value)) {
      out << (**p ? "true" : "false");
    } else {
      out << '"';  // quoted, so any name reads back as the same string
      for (char ch : *std::get<std::string*>(f.value)) {
        if (ch == '"' || ch == '\\') out << '\\';
        out << ch;
      }
      out << '"';
    }
    out << "\n";
  }
  return out.str();
}

}  // namespace anyrig::tokenizer
