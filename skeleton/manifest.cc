#include "skeleton/manifest.h"

#include <fstream>
#include <sstream>

#include "skeleton/file_io.h"

namespace anyrig {
namespace {

// A JSON reader just big enough for manifest lines: objects of strings, string arrays and
// scalars (numbers, true/false/null are skipped over).
class LineParser {
 public:
  LineParser(const std::string& text, std::string where) : s_(text), where_(std::move(where)) {}

  Status Parse(ManifestEntry* entry) {
    Skip();
    if (!Eat('{')) return Fail("expected '{' at the start of the line");
    Skip();
    if (Eat('}')) return Finish();
    while (true) {
      std::string key;
      if (Status st = String(&key); !st.ok()) return st;
      Skip();
      if (!Eat(':')) return Fail("expected ':' after key \"" + key + "\"");
      Skip();
      std::string* target = Field(entry, key);
      if (key == "captions") {
        if (Status st = StringArray(&entry->captions); !st.ok()) return st;
      } else if (target != nullptr) {
        if (Status st = String(target); !st.ok()) return st.WithPrefix("key \"" + key + "\"");
      } else if (Status st = SkipValue(); !st.ok()) {
        return st;
      }
      Skip();
      if (Eat('}')) return Finish();
      if (!Eat(',')) return Fail("expected ',' or '}' after the value of \"" + key + "\"");
      Skip();
    }
  }

 private:
  static std::string* Field(ManifestEntry* e, const std::string& key) {
    if (key == "file") return &e->file;
    if (key == "source") return &e->source;
    if (key == "species") return &e->species;
    if (key == "family") return &e->family;
    if (key == "skeleton") return &e->skeleton;
    if (key == "split") return &e->split;
    return nullptr;
  }
  Status Finish() {
    Skip();
    return i_ == s_.size() ? Status::Ok() : Fail("unexpected text after the closing '}'");
  }
  Status Fail(const std::string& what) const {
    return Status::Error(where_ + ": column " + std::to_string(i_ + 1) + ": " + what);
  }
  void Skip() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\r')) ++i_;
  }
  bool Eat(char c) {
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  static void AppendUtf8(unsigned cp, std::string* out) {
    if (cp < 0x80) {
      *out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      *out += static_cast<char>(0xC0 | (cp >> 6));
      *out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      *out += static_cast<char>(0xE0 | (cp >> 12));
      *out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      *out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      *out += static_cast<char>(0xF0 | (cp >> 18));
      *out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      *out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      *out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }
  bool Hex4(unsigned* out) {
    if (i_ + 4 > s_.size()) return false;
    *out = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = s_[i_++];
      *out <<= 4;
      if (c >= '0' && c <= '9') *out |= c - '0';
      else if (c >= 'a' && c <= 'f') *out |= c - 'a' + 10;
      else if (c >= 'A' && c <= 'F') *out |= c - 'A' + 10;
      else return false;
    }
    return true;
  }
  Status String(std::string* out) {
    if (!Eat('"')) return Fail("expected a string");
    out->clear();
    while (i_ < s_.size()) {
      const char c = s_[i_++];
      if (c == '"') return Status::Ok();
      if (c != '\\') {
        *out += c;
        continue;
      }
      if (i_ >= s_.size()) break;
      const char e = s_[i_++];
      switch (e) {
        case '"': case '\\': case '/': *out += e; break;
        case 'b': *out += '\b'; break;
        case 'f': *out += '\f'; break;
        case 'n': *out += '\n'; break;
        case 'r': *out += '\r'; break;
        case 't': *out += '\t'; break;
        case 'u': {
          unsigned cp;
          if (!Hex4(&cp)) return Fail("bad \\u escape");
          if (cp >= 0xD800 && cp < 0xDC00) {  // surrogate pair
            unsigned lo;
            if (!Eat('\\') || !Eat('u') || !Hex4(&lo) || lo < 0xDC00 || lo > 0xDFFF) {
              return Fail("unpaired surrogate in \\u escape");
            }
            cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          }
          AppendUtf8(cp, out);
          break;
        }
        default: return Fail(std::string("unknown escape \\") + e);
      }
    }
    return Fail("unterminated string");
  }
  Status StringArray(std::vector<std::string>* out) {
    out->clear();
    if (!Eat('[')) return Fail("expected a list of strings for \"captions\"");
    Skip();
    if (Eat(']')) return Status::Ok();
    while (true) {
      std::string item;
      if (Status st = String(&item); !st.ok()) return st;
      out->push_back(std::move(item));
      Skip();
      if (Eat(']')) return Status::Ok();
      if (!Eat(',')) return Fail("expected ',' or ']' in \"captions\"");
      Skip();
    }
  }
  // Scalars and (flat or nested) containers of keys anyrig does not use.
  Status SkipValue() {
    if (i_ < s_.size() && s_[i_] == '"') {
      std::string ignored;
      return String(&ignored);
    }
    if (Eat('[') || Eat('{')) {
      int depth = 1;
      while (i_ < s_.size() && depth > 0) {
        if (s_[i_] == '"') {
          std::string ignored;
          if (Status st = String(&ignored); !st.ok()) return st;
          continue;
        }
        if (s_[i_] == '[' || s_[i_] == '{') ++depth;
        if (s_[i_] == ']' || s_[i_] == '}') --depth;
        ++i_;
      }
      return depth == 0 ? Status::Ok() : Fail("unterminated list or object");
    }
    const size_t start = i_;
    while (i_ < s_.size() && s_[i_] != ',' && s_[i_] != '}' && s_[i_] != ' ') ++i_;
    return i_ > start ? Status::Ok() : Fail("expected a value");
  }

  const std::string& s_;
  std::string where_;
  size_t i_ = 0;
};

}  // namespace

Result<std::vector<ManifestEntry>> ParseManifest(const std::string& text,
                                                 const std::string& name) {
  std::vector<ManifestEntry> entries;
  std::istringstream in(text);
  int number = 0;
  for (std::string line; std::getline(in, line);) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    ManifestEntry entry;
    entry.line = number;
    const std::string where = name + ":" + std::to_string(number);
    if (Status st = LineParser(line, where).Parse(&entry); !st.ok()) return st;
    if (entry.file.empty()) return Status::Error(where + ": missing \"file\"");
    entries.push_back(std::move(entry));
  }
  return entries;
}

Result<std::vector<ManifestEntry>> ReadManifest(const std::string& path) {
  Result<std::string> text = ReadWholeFile(path);
  if (!text.ok()) return text.status();
  return ParseManifest(*text, path);
}

std::string ManifestClipPath(const std::string& manifest_path, const ManifestEntry& entry) {
  if (!entry.file.empty() && entry.file[0] == '/') return entry.file;
  const size_t slash = manifest_path.rfind('/');
  return (slash == std::string::npos ? "." : manifest_path.substr(0, slash)) + "/" + entry.file;
}

}  // namespace anyrig
