// BVH reader and writer. The reader is a hand-written, iterative tokenizer over one buffer:
// no recursion (100,000 nested joints are an error, not a stack overflow), no iostream per
// number, and no allocation sized by a count the file declares.
//
// Decisions on inputs other tools treat differently (each tolerated quirk adds a warning):
// - More frame lines than `Frames:` declares: all are read (as Blender does). Fewer: the lines
//   present are read. A declared count beyond max_frames only warns; reading more than
//   max_frames frames is an error.
// - Position channels replace the OFFSET component they name (Blender semantics). Where a joint
//   lists only some position channels, the others keep the OFFSET value (three.js agrees;
//   Blender's importer sets them to 0). The portable writer always lists all three.
// - Errors: duplicate joint names, a second ROOT, a channel listed twice, End Site with
//   CHANNELS, a missing OFFSET, Frame Time <= 0, non-finite numbers, a NUL byte (binary file).
// - A UTF-8 byte order mark is skipped; CR before LF is whitespace.
#include "skeleton/bvh.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include "skeleton/escape.h"
#include "skeleton/features.h"
#include "skeleton/file_io.h"
#include "skeleton/rotation.h"

namespace anyrig {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

// ---------------------------------------------------------------------------------------------
// Reader

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

// Parses a decimal number (optional sign, scientific notation). Returns the end of the number
// or nullptr when the text is not one. Accepts "nan"/"inf" so the caller can name them.
const char* ParseDouble(const char* begin, const char* end, double* value) {
  const char* p = begin;
  if (p < end && *p == '+') ++p;  // from_chars rejects a leading '+'
  // Fast path (Clinger): at most 15 significant digits and a small decimal exponent give a
  // mantissa and a power of ten that are both exact doubles, so one correctly rounded
  // multiply or divide is the correctly rounded result. Everything else goes to from_chars.
  {
    static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                        1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                        1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
    const char* q = p;
    const bool negative = q < end && *q == '-';
    if (negative) ++q;
    std::uint64_t mantissa = 0;
    int digits = 0, exponent = 0;
    const char* digits_start = q;
    while (q < end && *q >= '0' && *q <= '9') {
      mantissa = mantissa * 10 + static_cast<unsigned>(*q - '0');
      if (mantissa != 0) ++digits;
      ++q;
    }
    bool any_digit = q != digits_start;
    if (q < end && *q == '.') {
      ++q;
      const char* fraction_start = q;
      while (q < end && *q >= '0' && *q <= '9') {
        mantissa = mantissa * 10 + static_cast<unsigned>(*q - '0');
        if (mantissa != 0) ++digits;
        ++q;
      }
      exponent -= static_cast<int>(q - fraction_start);
      any_digit = any_digit || q != fraction_start;
    }
    bool simple = any_digit && digits <= 15;
    if (simple && q < end && (*q == 'e' || *q == 'E')) {
      const char* e = q + 1;
      bool e_negative = false;
      if (e < end && (*e == '-' || *e == '+')) e_negative = *e++ == '-';
      int e_value = 0;
      const char* e_start = e;
      while (e < end && *e >= '0' && *e <= '9' && e_value < 10000)
        e_value = e_value * 10 + (*e++ - '0');
      if (e == e_start || (e < end && *e >= '0' && *e <= '9')) {
        simple = false;
      } else {
        exponent += e_negative ? -e_value : e_value;
        q = e;
      }
    }
    if (simple && exponent >= -22 && exponent <= 22) {
      double v = static_cast<double>(mantissa);
      v = exponent < 0 ? v / kPow10[-exponent] : v * kPow10[exponent];
      *value = negative ? -v : v;
      return q;
    }
  }
  auto [ptr, ec] = std::from_chars(p, end, *value, std::chars_format::general);
  if (ec == std::errc::result_out_of_range) {
    *value = std::numeric_limits<double>::infinity();
    return ptr;
  }
  if (ec != std::errc()) return nullptr;
  return ptr;
}

std::string Quote(std::string_view s) { return "'" + EscapeForMessage(s, 40) + "'"; }

class BvhParser {
 public:
  BvhParser(std::string_view text, const std::string& name, const BvhReadOptions& options)
      : text_(text), name_(name), options_(options), pos_(0), line_(1) {}

  Result<BvhFile> Parse();

 private:
  struct ChannelPlan {
    int joint;
    Channel channel;
  };

  Status Error(int line, const std::string& what) const {
    return Status::Error(name_ + ":" + std::to_string(line) + ": " + what);
  }
  void Warn(int line, const std::string& what) {
    result_.warnings.push_back(name_ + ":" + std::to_string(line) + ": " + what);
  }

  bool AtEnd() const { return pos_ >= text_.size(); }
  // Skips whitespace and newlines, counting lines.
  void SkipWhitespace() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n') {
        ++line_;
      } else if (!IsSpace(c)) {
        break;
      }
      ++pos_;
    }
  }
  // Next whitespace-delimited token (empty at end of input); token_line_ is its line.
  std::string_view NextToken() {
    SkipWhitespace();
    token_line_ = line_;
    const size_t start = pos_;
    // Braces are tokens of their own even without spaces around them ("}}").
    if (pos_ < text_.size() && (text_[pos_] == '{' || text_[pos_] == '}')) {
      ++pos_;
    } else {
      while (pos_ < text_.size() && !IsSpace(text_[pos_]) && text_[pos_] != '\n' &&
             text_[pos_] != '{' && text_[pos_] != '}') {
        ++pos_;
      }
    }
    return text_.substr(start, pos_ - start);
  }
  // The rest of the current line, trimmed; consumes the newline.
  std::string_view RestOfLine() {
    while (pos_ < text_.size() && IsSpace(text_[pos_])) ++pos_;
    const size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    size_t stop = pos_;
    while (stop > start && IsSpace(text_[stop - 1])) --stop;
    return text_.substr(start, stop - start);
  }
  Status ReadNumber(const char* what, double* value) {
    const std::string_view token = NextToken();
    if (token.empty())
      return Error(token_line_, std::string("file ends where ") + what + " was expected");
    const char* end = ParseDouble(token.data(), token.data() + token.size(), value);
    if (end != token.data() + token.size()) {
      return Error(token_line_, std::string("expected ") + what + ", found " + Quote(token));
    }
    if (!std::isfinite(*value)) {
      return Error(token_line_, std::string(what) + " is not finite: " + Quote(token));
    }
    return Status::Ok();
  }

  Status ParseHierarchy();
  Status ParseMotion();

  std::string_view text_;
  const std::string& name_;
  const BvhReadOptions& options_;
  size_t pos_;
  int line_;
  int token_line_ = 1;
  BvhFile result_;
  std::vector<ChannelPlan> plan_;  // [C] the frame layout: joint and channel of each number
};

Status BvhParser::ParseHierarchy() {
  Skeleton& sk = result_.skeleton;
  std::string_view token = NextToken();
  if (token != "HIERARCHY") {
    return Error(token_line_, token.empty() ? "empty file, expected HIERARCHY"
                                            : "expected HIERARCHY, found " + Quote(token));
  }
  // One entry per open '{': the joint index, or -1 for an End Site block.
  struct Open {
    int joint;
    int line;
    bool has_offset;
    bool has_channels;
  };
  std::vector<Open> stack;
  std::unordered_map<std::string, int> line_of_name;
  bool root_done = false;
  // Set by ROOT/JOINT/End Site: the next token must be '{' opening that item.
  int pending = -2;  // -2 none, -1 End Site, >= 0 joint index
  bool brace_on_name_line = false;
  int pending_line = 0;
  std::vector<int> end_site_of_block;  // parallel to stack: End Site index for End Site blocks

  auto open_block = [&](int line) -> Status {
    if (static_cast<int>(stack.size()) >= options_.max_depth) {
      return Error(line,
                   "hierarchy nested deeper than max_depth " + std::to_string(options_.max_depth));
    }
    stack.push_back(Open{pending, line, false, false});
    if (pending == -1) {
      EndSite site;
      site.parent = stack[stack.size() - 2].joint;
      sk.end_sites.push_back(site);
      end_site_of_block.push_back(static_cast<int>(sk.end_sites.size()) - 1);
    } else {
      end_site_of_block.push_back(-1);
    }
    pending = -2;
    return Status::Ok();
  };

  while (true) {
    if (brace_on_name_line) {
      brace_on_name_line = false;
      Status s = open_block(pending_line);
      if (!s.ok()) return s;
      continue;
    }
    token = NextToken();
    const int line = token_line_;
    if (pending != -2) {
      if (token != "{") {
        return Error(
            line,
            "expected '{' after " +
                (pending == -1 ? std::string("End Site") : "joint " + Quote(sk.names[pending])) +
                ", found " + (token.empty() ? std::string("end of file") : Quote(token)));
      }
      Status s = open_block(line);
      if (!s.ok()) return s;
      continue;
    }
    if (token.empty()) {
      if (stack.empty() && !root_done) return Error(line, "file ends before ROOT");
      if (stack.empty()) {
        if (!options_.read_motion) return Status::Ok();
        return Error(line, "file ends after the hierarchy, expected MOTION");
      }
      return Error(line, "file ends inside the hierarchy: " + std::to_string(stack.size()) +
                             " block(s) not closed, expected '}' (block opened at line " +
                             std::to_string(stack.back().line) + ")");
    }
    if (stack.empty()) {
      if (token == "ROOT" && !root_done) {
        // handled below with JOINT
      } else if (token == "ROOT") {
        return Error(line, "second ROOT; only one root hierarchy is supported");
      } else if (token == "MOTION" && root_done) {
        return Status::Ok();
      } else if (!root_done) {
        return Error(line, "expected ROOT, found " + Quote(token));
      } else {
        return Error(line, "expected MOTION after the hierarchy, found " + Quote(token));
      }
    }
    if (token == "ROOT" || token == "JOINT") {
      if (token == "JOINT" && (stack.empty() || stack.back().joint < 0)) {
        return Error(line, stack.empty() ? "JOINT outside ROOT" : "JOINT inside an End Site");
      }
      if (token == "ROOT" && !stack.empty()) {
        return Error(line, "ROOT inside a joint; only one root hierarchy is supported");
      }
      std::string_view joint_name = RestOfLine();
      if (joint_name.size() >= 2 && joint_name.back() == '{' &&
          IsSpace(joint_name[joint_name.size() - 2])) {
        joint_name.remove_suffix(1);
        while (!joint_name.empty() && IsSpace(joint_name.back())) joint_name.remove_suffix(1);
        brace_on_name_line = true;
        pending_line = line;
      }
      if (joint_name.empty() || joint_name == "{") {
        return Error(line, "expected a joint name after " + std::string(token));
      }
      // a brace in a name would end the joint when the file is written and read again
      if (joint_name.find_first_of("{}") != std::string_view::npos) {
        return Error(line, "joint name " + Quote(joint_name) + " holds a brace");
      }
      if (sk.num_joints() >= options_.max_joints) {
        return Error(line,
                     "more than max_joints " + std::to_string(options_.max_joints) + " joints");
      }
      std::string name_str(joint_name);
      auto [it, inserted] = line_of_name.emplace(name_str, line);
      if (!inserted) {
        return Error(line, "duplicate joint name " + Quote(joint_name) + " (first at line " +
                               std::to_string(it->second) + ")");
      }
      sk.names.push_back(std::move(name_str));
      sk.parents.push_back(stack.empty() ? -1 : stack.back().joint);
      sk.offsets.push_back(Eigen::Vector3d::Zero());
      sk.channels.emplace_back();
      pending = sk.num_joints() - 1;
      if (token == "ROOT") root_done = true;
      continue;
    }
    if (token == "End") {
      const std::string_view rest = RestOfLine();
      std::string_view site = rest;
      if (site.size() >= 2 && site.back() == '{' && IsSpace(site[site.size() - 2])) {
        site.remove_suffix(1);
        while (!site.empty() && IsSpace(site.back())) site.remove_suffix(1);
        brace_on_name_line = true;
        pending_line = line;
      }
      if (site != "Site")
        return Error(line, "expected 'End Site', found 'End " + std::string(rest) + "'");
      if (stack.back().joint < 0) return Error(line, "End Site inside an End Site");
      pending = -1;
      continue;
    }
    Open& top = stack.back();
    if (token == "}") {
      if (!top.has_offset) {
        return Error(
            line,
            (top.joint < 0 ? std::string("End Site") : "joint " + Quote(sk.names[top.joint])) +
                " has no OFFSET (block opened at line " + std::to_string(top.line) + ")");
      }
      stack.pop_back();
      end_site_of_block.pop_back();
      continue;
    }
    if (token == "OFFSET") {
      if (top.has_offset) return Error(line, "second OFFSET in one block");
      Eigen::Vector3d offset;
      for (int i = 0; i < 3; ++i) {
        Status s = ReadNumber("an OFFSET value", &offset[i]);
        if (!s.ok()) return s;
      }
      if (top.joint >= 0) {
        sk.offsets[top.joint] = offset;
      } else {
        sk.end_sites[end_site_of_block.back()].offset = offset;
      }
      top.has_offset = true;
      continue;
    }
    if (token == "CHANNELS") {
      if (top.joint < 0) return Error(line, "End Site cannot have CHANNELS");
      if (top.has_channels)
        return Error(line, "second CHANNELS in joint " + Quote(sk.names[top.joint]));
      top.has_channels = true;
      const std::string_view count_token = NextToken();
      int count = -1;
      auto [ptr, ec] =
          std::from_chars(count_token.data(), count_token.data() + count_token.size(), count);
      if (ec != std::errc() || ptr != count_token.data() + count_token.size() || count < 0 ||
          count > 6) {
        return Error(token_line_,
                     "expected a channel count 0..6 after CHANNELS, found " +
                         (count_token.empty() ? std::string("end of file") : Quote(count_token)));
      }
      std::vector<Channel>& channels = sk.channels[top.joint];
      for (int i = 0; i < count; ++i) {
        const std::string_view c = NextToken();
        static const char* kNames[] = {"Xposition", "Yposition", "Zposition",
                                       "Xrotation", "Yrotation", "Zrotation"};
        int found = -1;
        for (int k = 0; k < 6; ++k) {
          if (c == kNames[k]) found = k;
        }
        if (found < 0) {
          return Error(token_line_, "CHANNELS declares " + std::to_string(count) +
                                        " channels but channel " + std::to_string(i + 1) + " is " +
                                        (c.empty() ? std::string("end of file") : Quote(c)) +
                                        ", expected one of Xposition..Zrotation");
        }
        const Channel ch = static_cast<Channel>(found);
        if (std::find(channels.begin(), channels.end(), ch) != channels.end()) {
          return Error(token_line_, "channel " + std::string(c) + " listed twice in joint " +
                                        Quote(sk.names[top.joint]));
        }
        channels.push_back(ch);
      }
      continue;
    }
    return Error(line, "expected OFFSET, CHANNELS, JOINT, End Site or '}', found " + Quote(token));
  }
}

Status BvhParser::ParseMotion() {
  Skeleton& sk = result_.skeleton;
  // "Frames:" N (also "Frames :" or "Frames:N").
  std::string_view token = NextToken();
  int line = token_line_;
  const int frames_line = line;
  std::string_view count_text;
  if (token.substr(0, 6) == "Frames") {
    count_text = token.substr(6);
    if (count_text.empty()) count_text = NextToken();
    if (!count_text.empty() && count_text[0] == ':') {
      count_text.remove_prefix(1);
      if (count_text.empty()) count_text = NextToken();
    } else {
      return Error(line, "expected 'Frames:' after MOTION");
    }
  } else {
    return Error(line, "expected 'Frames:' after MOTION, found " +
                           (token.empty() ? std::string("end of file") : Quote(token)));
  }
  long long declared = -1;
  {
    auto [ptr, ec] =
        std::from_chars(count_text.data(), count_text.data() + count_text.size(), declared);
    if (ec != std::errc() || ptr != count_text.data() + count_text.size() || declared < 0) {
      return Error(token_line_,
                   "expected a frame count after 'Frames:', found " +
                       (count_text.empty() ? std::string("end of file") : Quote(count_text)));
    }
  }
  token = NextToken();
  line = token_line_;
  if (token != "Frame") {
    return Error(line, "expected 'Frame Time:', found " +
                           (token.empty() ? std::string("end of file") : Quote(token)));
  }
  token = NextToken();
  std::string_view time_text;
  if (token == "Time:") {
    time_text = NextToken();
  } else if (token == "Time") {
    token = NextToken();
    if (token.substr(0, 1) != ":") return Error(token_line_, "expected 'Frame Time:'");
    time_text = token.size() > 1 ? token.substr(1) : NextToken();
  } else if (token.substr(0, 5) == "Time:") {
    time_text = token.substr(5);
  } else {
    return Error(token_line_, "expected 'Frame Time:'");
  }
  double frame_time = 0.0;
  const char* end = ParseDouble(time_text.data(), time_text.data() + time_text.size(), &frame_time);
  if (time_text.empty() || end != time_text.data() + time_text.size()) {
    return Error(token_line_,
                 "expected a number after 'Frame Time:', found " +
                     (time_text.empty() ? std::string("end of file") : Quote(time_text)));
  }
  if (!std::isfinite(frame_time) || frame_time <= 0.0) {
    return Error(token_line_,
                 "Frame Time must be a positive number of seconds, found " + Quote(time_text));
  }
  // Move to the start of the next line: frame lines follow.
  while (pos_ < text_.size() && text_[pos_] != '\n') {
    if (!IsSpace(text_[pos_])) {
      return Error(line_, "unexpected text after Frame Time: " + Quote(text_.substr(pos_, 20)));
    }
    ++pos_;
  }

  Motion& m = result_.motion;
  const int num_joints = sk.num_joints();
  m.fps = 1.0 / frame_time;
  m.num_joints = num_joints;
  const size_t num_channels = plan_.size();
  if (declared > options_.max_frames) {
    Warn(line, "declares " + std::to_string(declared) + " frames, more than max_frames " +
                   std::to_string(options_.max_frames) + "; reading the frame lines present");
  }

  if (num_channels == 0) {
    // No numbers per frame: frames are not visible as lines, so trust the declared count.
    if (declared > options_.max_frames) {
      return Error(line, "declares " + std::to_string(declared) + " frames, more than max_frames " +
                             std::to_string(options_.max_frames));
    }
    m = Motion::RestPose(sk, static_cast<int>(declared), m.fps);
    return Status::Ok();
  }

  // Each number takes at least two bytes ("0 "), which bounds the frames the rest can hold.
  const size_t remaining = text_.size() - pos_;
  const size_t max_possible = remaining / (2 * num_channels) + 1;
  const size_t reserve =
      std::min<size_t>(std::min<size_t>(static_cast<size_t>(declared), max_possible),
                       static_cast<size_t>(options_.max_frames));
  m.rotations.reserve(reserve * num_joints);
  m.translations.reserve(reserve * num_joints);

  std::vector<double> values(num_channels);
  long frames = 0;
  while (pos_ < text_.size()) {
    // One line: skip the newline that ends the previous one.
    if (text_[pos_] == '\n') {
      ++pos_;
      ++line_;
    }
    const char* p = text_.data() + pos_;
    const char* line_end = static_cast<const char*>(std::memchr(p, '\n', text_.size() - pos_));
    if (line_end == nullptr) line_end = text_.data() + text_.size();
    size_t count = 0;
    while (true) {
      while (p < line_end && IsSpace(*p)) ++p;
      if (p >= line_end) break;
      double v;
      const char* q = ParseDouble(p, line_end, &v);
      if (q == nullptr || (q < line_end && !IsSpace(*q))) {
        const char* tok_end = p;
        while (tok_end < line_end && !IsSpace(*tok_end)) ++tok_end;
        return Error(line_, "frame " + std::to_string(frames) + " value " +
                                std::to_string(count + 1) +
                                " is not a number: " + Quote(std::string_view(p, tok_end - p)));
      }
      if (!std::isfinite(v)) {
        return Error(line_, "frame " + std::to_string(frames) + " value " +
                                std::to_string(count + 1) +
                                " is not finite: " + Quote(std::string_view(p, q - p)));
      }
      if (count < num_channels) values[count] = v;
      ++count;
      p = q;
    }
    pos_ = line_end - text_.data();
    if (count == 0) continue;  // blank line
    if (count != num_channels) {
      return Error(line_, "frame " + std::to_string(frames) + " has " + std::to_string(count) +
                              " numbers, expected " + std::to_string(num_channels));
    }
    if (frames >= options_.max_frames) {
      return Error(line_,
                   "more than max_frames " + std::to_string(options_.max_frames) + " frames");
    }
    // Convert: translations start at the OFFSET, rotations compose in channel order.
    const size_t base = m.translations.size();
    for (int j = 0; j < num_joints; ++j) {
      m.translations.push_back(sk.offsets[j]);
      m.rotations.push_back(Eigen::Quaterniond::Identity());
    }
    for (size_t c = 0; c < num_channels; ++c) {
      const ChannelPlan& cp = plan_[c];
      const int axis = static_cast<int>(cp.channel) % 3;
      if (IsPositionChannel(cp.channel)) {
        m.translations[base + cp.joint][axis] = values[c];
      } else {
        const double half = 0.5 * values[c] * kDegToRad;
        const double s = std::sin(half);
        Eigen::Quaterniond r(std::cos(half), 0.0, 0.0, 0.0);
        r.coeffs()[axis] = s;  // coeffs() is (x, y, z, w)
        Eigen::Quaterniond& q = m.rotations[base + cp.joint];
        q = q * r;
      }
    }
    ++frames;
  }
  m.num_frames = static_cast<int>(frames);
  if (frames != declared) {
    Warn(frames_line, "declares " + std::to_string(declared) + " frames but holds " +
                          std::to_string(frames) + " frame lines; read all " +
                          std::to_string(frames));
  }
  return Status::Ok();
}

Result<BvhFile> BvhParser::Parse() {
  if (text_.size() >= 3 && text_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;
  const size_t nul = text_.find('\0');
  if (nul != std::string_view::npos) {
    const int nul_line = 1 + static_cast<int>(std::count(text_.begin(), text_.begin() + nul, '\n'));
    return Error(nul_line, "binary data (a NUL byte), expected a text BVH file");
  }
  Status s = ParseHierarchy();
  if (!s.ok()) return s;
  Skeleton& sk = result_.skeleton;
  s = sk.Validate();
  if (!s.ok()) return s.WithPrefix(name_);
  for (int j = 0; j < sk.num_joints(); ++j) {
    for (Channel c : sk.channels[j]) plan_.push_back(ChannelPlan{j, c});
  }
  result_.motion.num_joints = sk.num_joints();
  if (!options_.read_motion) return std::move(result_);
  s = ParseMotion();
  if (!s.ok()) return s;
  return std::move(result_);
}

// ---------------------------------------------------------------------------------------------
// Writer

// Full Euler order for a joint whose rotation channels name `axes` (0..3 of them): the listed
// axes first, then the missing ones in X, Y, Z order.
EulerOrder CompleteOrder(const std::vector<int>& axes) {
  EulerOrder order{};
  int n = 0;
  for (int a : axes) order[n++] = a;
  for (int a = 0; a < 3 && n < 3; ++a) {
    if (std::find(axes.begin(), axes.end(), a) == axes.end()) order[n++] = a;
  }
  return order;
}

std::vector<int> RotationAxes(const std::vector<Channel>& channels) {
  std::vector<int> axes;
  for (Channel c : channels) {
    if (!IsPositionChannel(c)) axes.push_back(static_cast<int>(c) % 3);
  }
  return axes;
}

struct JointLayout {
  std::string name;
  Eigen::Vector3d offset;
  std::vector<Channel> channels;
  EulerOrder order;  // full order used to decompose the rotation
  int num_rotation;  // rotation channels written (the first num_rotation angles of `order`)
};

void AppendNumber(std::string* out, double v, int precision) {
  if (v == 0.0) v = 0.0;  // no "-0"
  char buf[64];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general, precision);
  out->append(buf, ptr);
}

// A local translation further than this from the OFFSET counts as animated: 1e-6 of the
// longest OFFSET, far above print rounding and far below any visible motion.
double TranslationTolerance(const Skeleton& sk) {
  double scale = 1e-12;
  for (const Eigen::Vector3d& o : sk.offsets) scale = std::max(scale, o.norm());
  return 1e-6 * scale;
}

std::vector<JointLayout> PlanLayout(const Skeleton& sk, const Motion& motion,
                                    const BvhWriteOptions& options) {
  const int num_joints = sk.num_joints();
  std::optional<EulerOrder> forced;
  if (!options.euler_order.empty()) {
    Result<EulerOrder> parsed = ParseEulerOrder(options.euler_order);
    if (!parsed.ok()) throw std::invalid_argument(parsed.status().message());
    forced = *parsed;
  }
  // Default order for joints with fewer than 3 rotation channels in portable mode.
  EulerOrder fallback{2, 1, 0};
  for (int j = 0; j < num_joints; ++j) {
    const std::vector<int> axes = RotationAxes(sk.channels[j]);
    if (axes.size() == 3) {
      fallback = CompleteOrder(axes);
      break;
    }
  }
  const double tolerance = TranslationTolerance(sk);

  std::vector<JointLayout> layout(num_joints);
  std::unordered_set<std::string> used;
  for (int j = 0; j < num_joints; ++j) {
    JointLayout& jl = layout[j];
    const std::vector<int> axes = RotationAxes(sk.channels[j]);
    jl.offset = sk.offsets[j];
    if (options.keep_layout) {
      jl.name = sk.names[j];
      if (forced) {
        for (Channel c : sk.channels[j]) {
          if (IsPositionChannel(c)) jl.channels.push_back(c);
        }
        jl.order = *forced;
        jl.num_rotation = 3;
      } else {
        jl.channels = sk.channels[j];
        jl.order = CompleteOrder(axes);
        jl.num_rotation = static_cast<int>(axes.size());
        continue;
      }
    } else {
      // Portable: no whitespace in names, unique after the change, never empty.
      std::string name = sk.names[j];
      for (char& c : name) {
        if (IsSpace(c) || c == '\n' || c == '{' || c == '}') c = '_';
      }
      if (name.empty()) name = "joint";
      if (!used.insert(name).second) {
        for (int k = 2;; ++k) {
          const std::string candidate = name + "_" + std::to_string(k);
          if (used.insert(candidate).second) {
            name = candidate;
            break;
          }
        }
      }
      jl.name = name;
      bool animated = j == 0 && motion.num_frames > 0;
      for (int t = 0; t < motion.num_frames && !animated; ++t) {
        animated = (motion.translation(t, j) - sk.offsets[j]).cwiseAbs().maxCoeff() > tolerance;
      }
      if (animated) {
        jl.offset = Eigen::Vector3d::Zero();
        jl.channels = {Channel::kXposition, Channel::kYposition, Channel::kZposition};
      }
      jl.order = forced ? *forced : (axes.size() == 3 ? CompleteOrder(axes) : fallback);
      jl.num_rotation = 3;
    }
    for (int i = 0; i < 3; ++i) jl.channels.push_back(static_cast<Channel>(3 + jl.order[i]));
  }
  return layout;
}

}  // namespace

Result<BvhFile> ReadBvhString(const std::string& text, const std::string& name,
                              const BvhReadOptions& options) {
  // Old Mac files end lines with a lone CR (Blender and three.js read them): make each a
  // newline, so lines count as the file's author sees them. CR LF stays as it is.
  size_t lone = text.find('\r');
  while (lone != std::string::npos && lone + 1 < text.size() && text[lone + 1] == '\n') {
    lone = text.find('\r', lone + 1);
  }
  if (lone == std::string::npos) {
    BvhParser parser(text, name, options);
    return parser.Parse();
  }
  std::string unix_text = text;
  for (size_t i = lone; i < unix_text.size(); ++i) {
    if (unix_text[i] == '\r' && (i + 1 == unix_text.size() || unix_text[i + 1] != '\n')) {
      unix_text[i] = '\n';
    }
  }
  BvhParser parser(unix_text, name, options);
  return parser.Parse();
}

Result<BvhFile> ReadBvhFile(const std::string& path, const BvhReadOptions& options) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) {
    return Status::Error(path + ": cannot open: " + std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode)) return Status::Error(path + ": is a directory, expected a BVH file");
  // Devices and pipes could block or never end; a BVH file is a regular file.
  if (!S_ISREG(st.st_mode))
    return Status::Error(path + ": not a regular file, expected a BVH file");
  if (options.max_file_bytes > 0 && st.st_size > options.max_file_bytes) {
    return Status::Error(path + ": file is " + std::to_string(st.st_size) +
                         " bytes, more than max_file_bytes " +
                         std::to_string(options.max_file_bytes));
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return Status::Error(path + ": cannot open: " + std::strerror(errno));
  std::string text;
  text.resize(static_cast<size_t>(st.st_size));
  const size_t got = text.empty() ? 0 : std::fread(text.data(), 1, text.size(), f);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) return Status::Error(path + ": read error");
  text.resize(got);
  return ReadBvhString(text, path, options);
}

std::string WriteBvhString(const Skeleton& skeleton, const Motion& motion,
                           const BvhWriteOptions& options) {
  Status valid = skeleton.Validate();
  if (!valid.ok()) throw std::invalid_argument("WriteBvhString: " + valid.message());
  if (motion.num_frames > 0 &&
      (motion.num_joints != skeleton.num_joints() ||
       motion.rotations.size() != static_cast<size_t>(motion.num_frames) * skeleton.num_joints() ||
       motion.translations.size() != motion.rotations.size())) {
    throw std::invalid_argument("WriteBvhString: motion has " + std::to_string(motion.num_joints) +
                                " joints, skeleton " + std::to_string(skeleton.num_joints()));
  }
  if (!(motion.fps > 0.0) || !std::isfinite(motion.fps)) {
    throw std::invalid_argument("WriteBvhString: fps must be positive");
  }
  const int precision = std::clamp(options.precision, 1, 17);
  const std::vector<JointLayout> layout = PlanLayout(skeleton, motion, options);
  const int num_joints = skeleton.num_joints();

  // A translation the layout cannot store (no position channels on that joint) is folded into
  // the parent's rotation so the bone keeps its direction (DESIGN.md section 3).
  const Motion* source = &motion;
  Motion folded;
  {
    const double tolerance = TranslationTolerance(skeleton);
    std::vector<bool> has_channel(num_joints, false);
    bool needs_fold = false;
    for (int j = 0; j < num_joints; ++j) {
      for (Channel c : layout[j].channels) has_channel[j] = has_channel[j] || IsPositionChannel(c);
      for (int t = 0; j > 0 && !has_channel[j] && !needs_fold && t < motion.num_frames; ++t) {
        needs_fold =
            (motion.translation(t, j) - skeleton.offsets[j]).cwiseAbs().maxCoeff() > tolerance;
      }
    }
    if (needs_fold) {
      folded = motion;
      const Status s = FoldTranslationsIntoParents(skeleton, has_channel, &folded);
      if (!s.ok()) throw std::invalid_argument("WriteBvhString: " + s.message());
      source = &folded;
    }
  }

  std::string out;
  out.reserve(4096 + static_cast<size_t>(motion.num_frames) * num_joints * 6 * (precision + 3));
  out += "HIERARCHY\n";
  // End Sites of each joint, written after its child joints.
  std::vector<std::vector<int>> sites(num_joints);
  for (size_t e = 0; e < skeleton.end_sites.size(); ++e)
    sites[skeleton.end_sites[e].parent].push_back(static_cast<int>(e));
  // Indentation is capped so a pathologically deep rig does not make the text quadratic.
  auto indent = [&](size_t depth) { out.append(std::min<size_t>(depth, 64), '\t'); };
  auto write_offset = [&](const Eigen::Vector3d& o) {
    out += "OFFSET";
    for (int i = 0; i < 3; ++i) {
      out += ' ';
      AppendNumber(&out, o[i], precision);
    }
    out += '\n';
  };
  std::vector<int> stack;
  auto close = [&]() {
    const int j = stack.back();
    const size_t depth = stack.size();
    for (int e : sites[j]) {
      indent(depth);
      out += "End Site\n";
      indent(depth);
      out += "{\n";
      indent(depth + 1);
      write_offset(skeleton.end_sites[e].offset);
      indent(depth);
      out += "}\n";
    }
    stack.pop_back();
    indent(stack.size());
    out += "}\n";
  };
  for (int j = 0; j < num_joints; ++j) {
    while (!stack.empty() && stack.back() != skeleton.parents[j]) close();
    const size_t depth = stack.size();
    indent(depth);
    out += j == 0 ? "ROOT " : "JOINT ";
    out += layout[j].name;
    out += '\n';
    indent(depth);
    out += "{\n";
    indent(depth + 1);
    write_offset(layout[j].offset);
    indent(depth + 1);
    out += "CHANNELS ";
    out += std::to_string(layout[j].channels.size());
    for (Channel c : layout[j].channels) {
      out += ' ';
      out += ChannelName(c);
    }
    out += '\n';
    stack.push_back(j);
  }
  while (!stack.empty()) close();

  out += "MOTION\nFrames: ";
  out += std::to_string(motion.num_frames);
  out += "\nFrame Time: ";
  AppendNumber(&out, 1.0 / motion.fps, 9);
  out += '\n';
  for (int t = 0; t < motion.num_frames; ++t) {
    bool first = true;
    for (int j = 0; j < num_joints; ++j) {
      const JointLayout& jl = layout[j];
      Eigen::Vector3d angles = Eigen::Vector3d::Zero();
      if (jl.num_rotation > 0) angles = QuaternionToEuler(source->rotation(t, j), jl.order);
      int rotation_index = 0;
      for (Channel c : jl.channels) {
        if (!first) out += ' ';
        first = false;
        const double v = IsPositionChannel(c) ? source->translation(t, j)[static_cast<int>(c) % 3]
                                              : angles[rotation_index++];
        AppendNumber(&out, v, precision);
      }
    }
    out += '\n';
  }
  return out;
}

Status WriteBvhFile(const std::string& path, const Skeleton& skeleton, const Motion& motion,
                    const BvhWriteOptions& options) {
  std::string text;
  try {
    text = WriteBvhString(skeleton, motion, options);
  } catch (const std::invalid_argument& e) {
    return Status::Error(path + ": " + e.what());
  }
  return WriteFileAtomically(path, text);
}

}  // namespace anyrig
