#include "app/cli_args.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace anyrig::app {

bool ParseNumber(const std::string& text, double* out) {
  if (text.empty() || std::isspace(static_cast<unsigned char>(text[0]))) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (*end != '\0' || errno == ERANGE || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

bool ParseInteger(const std::string& text, long long lo, long long hi, long long* out) {
  if (text.empty() || std::isspace(static_cast<unsigned char>(text[0]))) return false;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (*end != '\0' || errno == ERANGE || v < lo || v > hi) return false;
  *out = v;
  return true;
}

bool ParseInteger(const std::string& text, int lo, int hi, int* out) {
  long long v = 0;
  if (!ParseInteger(text, static_cast<long long>(lo), static_cast<long long>(hi), &v)) return false;
  *out = static_cast<int>(v);
  return true;
}

std::string ParsedArgs::Get(const std::string& name, const std::string& fallback) const {
  auto it = values.find(name);
  return it == values.end() || it->second.empty() ? fallback : it->second.back();
}

std::vector<std::string> ParsedArgs::GetAll(const std::string& name) const {
  auto it = values.find(name);
  return it == values.end() ? std::vector<std::string>() : it->second;
}

Result<ParsedArgs> ParseArgs(const std::vector<std::string>& args, size_t first,
                             const std::vector<OptionSpec>& specs) {
  ParsedArgs out;
  for (size_t i = first; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--help" || arg == "-h") {
      out.help = true;
      continue;
    }
    if (arg.size() < 2 || arg[0] != '-') {
      out.positional.push_back(arg);
      continue;
    }
    if (arg == "--") {
      for (++i; i < args.size(); ++i) out.positional.push_back(args[i]);
      break;
    }
    std::string name = arg, value;
    bool inline_value = false;
    const size_t eq = arg.find('=');
    if (arg.rfind("--", 0) == 0 && eq != std::string::npos) {
      name = arg.substr(0, eq);
      value = arg.substr(eq + 1);
      inline_value = true;
    }
    const OptionSpec* spec = nullptr;
    for (const OptionSpec& s : specs) {
      if (s.name == name || (!s.short_name.empty() && s.short_name == name)) spec = &s;
    }
    if (spec == nullptr) return Status::Error("unknown option '" + arg + "' (see --help)");
    if (spec->value_name.empty()) {
      if (inline_value) return Status::Error("option " + spec->name + " takes no value");
    } else if (!inline_value) {
      if (i + 1 >= args.size()) {
        return Status::Error("option " + spec->name + " needs a value " + spec->value_name);
      }
      value = args[++i];
    }
    out.values[spec->name].push_back(value);
  }
  return out;
}

void PrintOptions(std::ostream& out, const std::vector<OptionSpec>& specs) {
  auto line = [&out](std::string left, const std::string& help) {
    if (left.size() < 24) left.resize(24, ' ');
    out << left << " " << help << "\n";
  };
  for (const OptionSpec& s : specs) {
    line("  " + (s.short_name.empty() ? "" : s.short_name + ", ") + s.name +
             (s.value_name.empty() ? "" : " " + s.value_name),
         s.help);
  }
  line("  -h, --help", "show this help");
}

}  // namespace anyrig::app
