// Command-line options of every `anyrig` subcommand: --name VALUE, --name=VALUE,
// short aliases, flags, repeatable options; anything unknown is an error that names it.
#pragma once

#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "skeleton/status.h"

namespace anyrig::app {

struct OptionSpec {
  std::string name;        // "--fps"
  std::string short_name;  // "-o" or empty
  std::string value_name;  // "N"; empty for a flag
  std::string help;        // one line, with the default
};

struct ParsedArgs {
  std::vector<std::string> positional;
  std::map<std::string, std::vector<std::string>> values;  // by long name, in order; flags: {""}
  bool help = false;

  bool Has(const std::string& name) const { return values.count(name) > 0; }
  // The last value given, or `fallback`.
  std::string Get(const std::string& name, const std::string& fallback = "") const;
  std::vector<std::string> GetAll(const std::string& name) const;
};

// args[first..] are parsed.
Result<ParsedArgs> ParseArgs(const std::vector<std::string>& args, size_t first,
                             const std::vector<OptionSpec>& specs);

void PrintOptions(std::ostream& out, const std::vector<OptionSpec>& specs);

// The whole of `text` as a finite number, or as an integer in [lo, hi]. False for "", "2x",
// " 3", "nan", "inf" or a value out of range, so an option never takes half of what was typed.
bool ParseNumber(const std::string& text, double* out);
bool ParseInteger(const std::string& text, long long lo, long long hi, long long* out);
// The same for an int option; `out` is left alone on failure.
bool ParseInteger(const std::string& text, int lo, int hi, int* out);

}  // namespace anyrig::app
