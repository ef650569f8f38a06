#include "skeleton/mirror.h"

#include <cctype>
#include <map>
#include <utility>

#include "skeleton/canonical.h"

namespace anyrig {

Result<std::vector<int>> MirrorPartners(const Skeleton& canonical) {
  const int J = canonical.num_joints();
  std::vector<int> partner(J);
  for (int j = 0; j < J; ++j) partner[j] = j;
  const auto pairs = FindSidePairs(canonical);
  if (pairs.empty()) return Status::Error("no left/right joint names to mirror by");
  for (const auto& [l, r] : pairs) {
    if (partner[l] != l || partner[r] != r) {
      return Status::Error("joint '" + canonical.names[l] + "' pairs with more than one joint");
    }
    partner[l] = r;
    partner[r] = l;
  }
  for (int j = 1; j < J; ++j) {
    const int p = canonical.parents[j];
    if (canonical.parents[partner[j]] != partner[p]) {
      return Status::Error("joint '" + canonical.names[j] + "' and its mirror '" +
                           canonical.names[partner[j]] + "' hang from joints that do not mirror");
    }
  }
  return partner;
}

Motion MirrorMotion(const Skeleton& canonical, const Motion& motion, const std::vector<int>& partners) {
  Motion out = motion;
  const int J = motion.num_joints;
  const auto reflect = [](const Eigen::Vector3d& v) { return Eigen::Vector3d(-v.x(), v.y(), v.z()); };
  for (int t = 0; t < motion.num_frames; ++t) {
    for (int j = 0; j < J; ++j) {
      const int p = partners[j];
      const Eigen::Quaterniond& q = motion.rotation(t, p);
      // M R M for the reflection M = diag(-1, 1, 1): the rotation axis reflects as a
      // pseudo-vector (x kept, y and z negated), the angle is kept.
      out.rotation(t, j) = Eigen::Quaterniond(q.w(), q.x(), -q.y(), -q.z());
      if (j == 0 || canonical.HasPositionChannels(j)) {
        out.translation(t, j) = reflect(motion.translation(t, p));
      } else {
        out.translation(t, j) = canonical.offsets[j];
      }
    }
  }
  return out;
}

std::string MirrorCaption(const std::string& caption) {
  static const std::map<std::string, std::string> kSwaps = {
      {"left", "right"},         {"right", "left"},
      {"leftward", "rightward"}, {"rightward", "leftward"},
      {"leftwards", "rightwards"}, {"rightwards", "leftwards"},
      {"clockwise", "counterclockwise"}, {"counterclockwise", "clockwise"},
      {"anticlockwise", "clockwise"},
  };
  const auto letter = [](char c) { return std::isalpha(static_cast<unsigned char>(c)) != 0; };
  std::string out;
  size_t i = 0;
  while (i < caption.size()) {
    if (!letter(caption[i])) {
      out += caption[i++];
      continue;
    }
    size_t end = i;
    while (end < caption.size() && letter(caption[end])) ++end;
    std::string word = caption.substr(i, end - i);
    // "counter-clockwise", "anti-clockwise": one word here
    for (const char* prefix : {"counter-", "anti-"}) {
      const size_t n = std::char_traits<char>::length(prefix);
      std::string head = caption.substr(i, n);
      for (char& c : head) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      if (head == prefix && caption.size() >= i + n + 9) {
        std::string rest = caption.substr(i + n, 9);
        for (char& c : rest) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        if (rest == "clockwise") {
          end = i + n + 9;
          word = caption.substr(i, n - 1) + caption.substr(i + n, 9);
        }
      }
    }
    std::string lower = word;
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const auto swap = kSwaps.find(lower);
    if (swap == kSwaps.end()) {
      out += word;
    } else {
      std::string swapped = swap->second;
      if (std::isupper(static_cast<unsigned char>(word[0]))) {
        swapped[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(swapped[0])));
      }
      out += swapped;
    }
    i = end;
  }
  return out;
}

}  // namespace anyrig
