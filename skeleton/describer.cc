#include "skeleton/describer.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <unordered_map>

#include "skeleton/escape.h"
#include "skeleton/file_io.h"
#include "skeleton/yaml_error.h"

namespace anyrig {
namespace {

// ---------------------------------------------------------------------------------------------
// Names
// ---------------------------------------------------------------------------------------------

enum class LimbWord { kNone, kArm, kLeg };

// What one joint name says. Every field is a hint; geometry and structure decide the rest.
struct NameInfo {
  std::vector<std::string> tokens;  // lower case
  int side = 0;                     // +1 left, -1 right, 0 silent or contradictory
  std::optional<BodyPart> part;     // axial or special part (tail, ear, wing, spine...)
  LimbWord limb = LimbWord::kNone;  // arm or leg vocabulary
  int front_back = 0;               // +1 front, -1 hind
  std::optional<ChainLevel> level;  // from anatomy words: thigh = proximal, hand = distal...
  bool digit = false;               // finger, thumb, toe
  int digit_index = 0;              // 1 thumb / big toe ... 5 little, 0 unknown
  bool helper = false;              // twist / share helper bone
  bool ground_word = false;         // foot, ankle, target: candidate ground target
  bool head_word = false;           // literally "head" (preferred over "face" for the head)
};

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Splits "mixamorig:LeftUpLeg" -> left up leg, "CC_Base_L_Upperarm" -> l upperarm,
// "LHipJoint" -> l hip joint, "Ear1_L" -> ear 1 l.
std::vector<std::string> Tokenize(const std::string& raw) {
  std::string s = raw;
  const size_t colon = s.rfind(':');
  if (colon != std::string::npos) s = s.substr(colon + 1);
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    if (!cur.empty()) out.push_back(Lower(cur));
    cur.clear();
  };
  for (size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (!std::isalnum(c)) {
      flush();
      continue;
    }
    if (!cur.empty()) {
      const unsigned char p = static_cast<unsigned char>(cur.back());
      const bool next_lower =
          i + 1 < s.size() && std::islower(static_cast<unsigned char>(s[i + 1]));
      const bool split = (std::islower(p) && std::isupper(c)) ||
                         (std::isalpha(p) && std::isdigit(c)) ||
                         (std::isdigit(p) && std::isalpha(c)) ||
                         (std::isupper(p) && std::isupper(c) && next_lower);
      if (split) flush();
    }
    cur += static_cast<char>(c);
  }
  flush();
  // Tool prefixes carry no anatomy.
  size_t first = 0;
  if (out.size() > 2 && out[0] == "cc" && out[1] == "base") first = 2;
  while (first < out.size() &&
         (out[first] == "mixamorig" || out[first] == "bip" || out[first] == "def")) {
    ++first;
  }
  out.erase(out.begin(), out.begin() + static_cast<long>(first));
  return out;
}

const std::set<std::string>& Vocabulary() {
  static const std::set<std::string> kWords = {
      "tongue",  "jaw",       "mouth",     "teeth",  "chin",      "lip",        "eye",
      "eyeball", "eyelid",    "ear",       "head",   "face",      "skull",      "facial",
      "neck",    "lowerneck", "upperneck", "tail",   "sting",     "stinger",    "wing",
      "fin",     "flipper",   "breast",    "belly",  "ribs",      "spine",      "chest",
      "torso",   "abdomen",   "waist",     "pelvis", "hips",      "hip",        "body",
      "thorax",  "lowerback", "upperback", "trunk",  "shoulders", "back",       "arm",
      "forearm", "upperarm",  "shoulder",  "shldr",  "clavicle",  "collar",     "elbow",
      "humerus", "radius",    "ulna",      "hand",   "palm",      "wrist",      "leg",
      "upleg",   "thigh",     "shin",      "calf",   "knee",      "femur",      "tibia",
      "fibula",  "hipjoint",  "buttock",   "foot",   "feet",      "ankle",      "hoof",
      "heel",    "paw",       "toe",       "toes",   "toebase",   "thumb",      "index",
      "ring",    "pinky",     "little",    "finger", "fingers",   "fingerbase", "twist",
      "share",   "helper"};
  return kWords;
}

bool In(const std::string& t, std::initializer_list<const char*> words) {
  for (const char* w : words) {
    if (t == w) return true;
  }
  return false;
}

NameInfo AnalyzeName(const std::string& name) {
  NameInfo info;
  info.tokens = Tokenize(name);
  // "lhumerus", "rhand": a side letter glued to a body word (CMU and Daz styles).
  for (std::string& t : info.tokens) {
    if (t.size() >= 4 && (t[0] == 'l' || t[0] == 'r') && !Vocabulary().count(t) &&
        Vocabulary().count(t.substr(1))) {
      const std::string side(1, t[0]);
      t = t.substr(1);
      info.tokens.insert(info.tokens.begin(), side);
      break;
    }
  }
  const std::vector<std::string>& tk = info.tokens;
  int left = 0, right = 0;
  for (const std::string& t : tk) {
    if (t == "l" || t == "left") ++left;
    if (t == "r" || t == "right") ++right;
  }
  if (left > 0 && right == 0) info.side = 1;
  if (right > 0 && left == 0) info.side = -1;

  bool has_number = false;
  bool has_leg_word = false;
  for (const std::string& t : tk) {
    if (std::isdigit(static_cast<unsigned char>(t[0]))) has_number = true;
    if (In(t,
           {"leg", "upleg", "thigh", "shin", "calf", "knee", "femur", "tibia", "fibula", "hipjoint",
            "buttock", "foot", "feet", "ankle", "hoof", "heel", "toe", "toes", "toebase"})) {
      has_leg_word = true;
    }
  }
  int arm_votes = 0, leg_votes = 0;
  int first_limb_word = static_cast<int>(tk.size());
  for (size_t i = 0; i < tk.size(); ++i) {
    const std::string& t = tk[i];
    const bool arm = In(
        t, {"arm",     "forearm", "upperarm", "shoulder", "shldr",   "clavicle",  "collar", "elbow",
            "humerus", "radius",  "ulna",     "hand",     "palm",    "wrist",     "thumb",  "index",
            "ring",    "pinky",   "little",   "finger",   "fingers", "fingerbase"});
    const bool leg = In(t, {"leg", "upleg", "thigh", "shin", "calf", "knee", "femur", "tibia",
                            "fibula", "hipjoint", "buttock", "foot", "feet", "ankle", "hoof",
                            "heel", "toe", "toes", "toebase"}) ||
                     (t == "hip" && info.side != 0);
    if (arm) ++arm_votes;
    if (leg) ++leg_votes;
    if ((arm || leg || t == "paw") && first_limb_word == static_cast<int>(tk.size())) {
      first_limb_word = static_cast<int>(i);
    }
    if (In(t, {"thumb", "index", "ring", "pinky", "little", "finger", "fingers", "fingerbase",
               "toe", "toes", "toebase"})) {
      info.digit = true;
    }
    if ((t == "mid" || t == "middle") && has_number && !has_leg_word) info.digit = true;
    if (t == "thumb" || t == "big") info.digit_index = 1;
    if (t == "index") info.digit_index = 2;
    if (t == "mid" || t == "middle") info.digit_index = 3;
    if (t == "ring") info.digit_index = 4;
    if (t == "pinky" || t == "little") info.digit_index = 5;
    if (In(t, {"twist", "share", "helper", "roll"})) info.helper = true;
    if (In(t, {"foot", "feet", "ankle", "hoof", "heel", "paw", "ik", "target"})) {
      info.ground_word = true;
    }
    if (t == "head") info.head_word = true;
  }
  if (!info.digit) info.digit_index = 0;
  // Leg words win over "shoulder" in "BackShoulder" (a hind-limb girdle in Quaternius rigs).
  if (leg_votes > 0 && (arm_votes == 0 || leg_votes >= arm_votes)) {
    info.limb = LimbWord::kLeg;
  } else if (arm_votes > 0) {
    info.limb = LimbWord::kArm;
  }
  for (size_t i = 0; i < tk.size(); ++i) {
    const std::string& t = tk[i];
    if (t == "front" || t == "fore") info.front_back = 1;
    if (t == "hind" || t == "rear") info.front_back = -1;
    // "BackLeg" is a hind leg, "LowerBack" and "FootBack" are not.
    if (t == "back" && static_cast<int>(i) < first_limb_word &&
        first_limb_word < static_cast<int>(tk.size()) &&
        (tk[first_limb_word] != "foot" || i + 1 == static_cast<size_t>(first_limb_word))) {
      info.front_back = -1;
    }
  }

  // Axial and special parts, most specific first.
  auto any = [&](std::initializer_list<const char*> words) {
    for (const std::string& t : tk) {
      if (In(t, words)) return true;
    }
    return false;
  };
  const bool limb_named = info.limb != LimbWord::kNone;
  if (any({"tongue"})) {
    info.part = BodyPart::kTongue;
  } else if (any({"jaw", "mouth", "teeth", "chin", "lip"})) {
    info.part = BodyPart::kJaw;
  } else if (any({"eye", "eyeball", "eyelid"})) {
    info.part = BodyPart::kEye;
  } else if (any({"ear"})) {
    info.part = BodyPart::kEar;
  } else if (any({"tail", "sting", "stinger"})) {
    info.part = BodyPart::kTail;
  } else if (any({"wing"})) {
    info.part = BodyPart::kWing;
  } else if (any({"fin", "flipper"})) {
    info.part = BodyPart::kFin;
  } else if (any({"breast", "belly", "ribs"})) {
    info.part = BodyPart::kSoftTissue;
  } else if (!limb_named && !info.digit && any({"head", "face", "skull", "facial"})) {
    info.part = BodyPart::kHead;
  } else if (!limb_named && !info.digit && any({"neck", "lowerneck", "upperneck"})) {
    info.part = BodyPart::kNeck;
  } else if (!limb_named && !info.digit &&
             (any({"spine", "chest", "torso", "abdomen", "waist", "pelvis", "hips", "body",
                   "thorax", "lowerback", "upperback", "trunk", "shoulders", "back"}) ||
              (any({"hip"}) && info.side == 0))) {
    info.part = BodyPart::kSpine;
  }

  // Level words (used inside limbs only).
  if (info.digit) {
    info.level = ChainLevel::kTip;
  } else if (any({"hand", "palm", "wrist", "foot", "feet", "ankle", "hoof", "paw", "heel"})) {
    info.level = ChainLevel::kDistal;
  } else if (any({"lower", "low", "forearm", "shin", "calf", "knee", "elbow", "tibia", "radius",
                  "ulna"})) {
    info.level = ChainLevel::kMiddle;
  } else if (any({"upper", "up", "upperarm", "upleg", "thigh", "humerus", "femur", "shldr"})) {
    info.level = ChainLevel::kProximal;
  } else if (any({"clavicle", "collar", "shoulder", "hipjoint", "buttock"}) ||
             (any({"hip"}) && info.side != 0)) {
    info.level = ChainLevel::kBase;
  }
  return info;
}

// ---------------------------------------------------------------------------------------------
// Geometry and structure
// ---------------------------------------------------------------------------------------------

struct Limb {
  int top = -1;             // first joint of the limb; its parent is on the trunk
  int side = 0;             // +1 left, -1 right
  std::vector<int> joints;  // the top's subtree, index order
  bool named_side = false;  // some joint name states the side
  BodyPart part = BodyPart::kAppendage;
  int pair = 0;
  bool reaches_ground = false;
  bool ground_target = false;  // a single joint the animation puts on the ground
  int target_of = -1;          // index into limbs: the limb this target serves
  double lowest_y = 0.0;
};

class Analysis {
 public:
  Analysis(const Skeleton& skeleton, const std::vector<Eigen::Vector3d>& positions,
           const std::vector<Eigen::Vector3d>& end_sites, const DescriberOptions& options)
      : sk_(skeleton), pos_(positions), ends_(end_sites), opt_(options) {}

  std::vector<JointDescription> Run();

 private:
  void Measure();
  void FindLimbs(int joint);
  bool OneSided(int joint, int* side) const;
  bool HasMirror(const Limb& limb) const;
  void ClassifyLimbs();
  void LabelAxial();
  std::vector<int> MainChain(const Limb& limb) const;
  bool GirdleShaped(const std::vector<int>& chain) const;
  void AssignLimbLevels(const Limb& limb, const std::vector<int>& chain, bool girdle);
  void AssignChainLevels(BodyPart part);
  void AssignRunLevels(BodyPart part, bool within_limbs);
  std::string Role(int joint) const;

  double X(int j) const { return pos_[j].x() - pos_[0].x(); }

  const Skeleton& sk_;
  const std::vector<Eigen::Vector3d>& pos_;
  const std::vector<Eigen::Vector3d>& ends_;
  const DescriberOptions& opt_;

  int num_ = 0;
  std::vector<std::vector<int>> children_;
  std::vector<std::vector<int>> subtree_;  // [J] joints of each subtree, index order
  std::vector<double> subtree_low_;        // [J] lowest y of the subtree, End Sites included
  std::vector<NameInfo> names_;
  std::vector<int> geo_side_;  // [J] +1, -1, 0 from the sign of x
  double height_ = 1.0, size_ = 1.0, ground_ = 0.0;
  std::vector<Limb> limbs_;
  std::vector<int> limb_of_;  // [J] index into limbs_ or -1 (trunk)
  std::vector<JointDescription> out_;
  int head_ = -1;
  std::vector<bool> carries_front_, carries_hind_;  // [J] front / hind limbs attach here
  bool limbless_ = false;  // no legs and no arms: the trunk itself moves the body
};

void Analysis::Measure() {
  num_ = sk_.num_joints();
  children_.assign(num_, {});
  for (int j = 1; j < num_; ++j) children_[sk_.parents[j]].push_back(j);
  Eigen::Vector3d lo = pos_[0], hi = pos_[0];
  for (const auto& p : pos_) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  for (const auto& p : ends_) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d extent = hi - lo;
  size_ = extent.maxCoeff();
  if (!(size_ > 1e-9)) size_ = 1.0;  // one joint, or every joint at one point
  height_ = extent.y() > 1e-3 * size_ ? extent.y() : size_;
  ground_ = lo.y();

  subtree_low_.assign(num_, 0.0);
  for (int j = 0; j < num_; ++j) subtree_low_[j] = pos_[j].y();
  for (size_t e = 0; e < sk_.end_sites.size() && e < ends_.size(); ++e) {
    const int p = sk_.end_sites[e].parent;
    if (p >= 0 && p < num_) subtree_low_[p] = std::min(subtree_low_[p], ends_[e].y());
  }
  for (int j = num_ - 1; j > 0; --j) {
    const int p = sk_.parents[j];
    subtree_low_[p] = std::min(subtree_low_[p], subtree_low_[j]);
  }
  subtree_.assign(num_, {});
  for (int j = num_ - 1; j >= 0; --j) {
    std::vector<int>& s = subtree_[j];
    s.push_back(j);
    for (int c : children_[j]) s.insert(s.end(), subtree_[c].begin(), subtree_[c].end());
    std::sort(s.begin(), s.end());
  }
  names_.resize(num_);
  geo_side_.assign(num_, 0);
  for (int j = 0; j < num_; ++j) {
    names_[j] = AnalyzeName(sk_.names[j]);
    const double x = X(j);
    if (std::abs(x) > opt_.side_tolerance * size_) geo_side_[j] = x > 0 ? 1 : -1;
  }
}

// A subtree is one-sided when its side votes nearly all agree: two per joint whose name states
// a side, one per joint off the center line. A few dissenting names (a mislabelled thumb) do
// not break a limb, and names outvote a rest pose that is wrong about the side.
bool Analysis::OneSided(int joint, int* side) const {
  int left = 0, right = 0;
  for (int j : subtree_[joint]) {
    if (names_[j].side > 0) left += 2;
    if (names_[j].side < 0) right += 2;
    if (geo_side_[j] > 0) ++left;
    if (geo_side_[j] < 0) ++right;
  }
  const int major = std::max(left, right), minor = std::min(left, right);
  if (major == 0 || 3 * minor > major) return false;
  *side = left > right ? 1 : -1;
  return true;
}

// An unnamed limb candidate counts only if another candidate mirrors it across x = x_root.
bool Analysis::HasMirror(const Limb& limb) const {
  const auto& a = limb.joints;
  for (int c = 1; c < num_; ++c) {
    if (std::binary_search(a.begin(), a.end(), c)) continue;
    int side = 0;
    if (subtree_[c].size() != a.size() || !OneSided(c, &side) || side != -limb.side) continue;
    double sum = 0.0;
    for (size_t i = 0; i < a.size(); ++i) {
      Eigen::Vector3d m = pos_[subtree_[c][i]];
      m.x() = 2.0 * pos_[0].x() - m.x();
      sum += (m - pos_[a[i]]).norm();
    }
    if (sum / a.size() < opt_.mirror_tolerance * size_) return true;
  }
  return false;
}

void Analysis::FindLimbs(int joint) {
  for (int c : children_[joint]) {
    int side = 0;
    if (OneSided(c, &side)) {
      Limb limb;
      limb.top = c;
      limb.side = side;
      limb.joints = subtree_[c];
      for (int j : limb.joints) limb.named_side |= names_[j].side != 0;
      // Trunk parts that sway to one side (a tail, a head turned away) have no side name.
      bool axial_name = true;
      for (int j : limb.joints) {
        const auto& p = names_[j].part;
        axial_name &=
            p && (*p == BodyPart::kTail || *p == BodyPart::kSpine || *p == BodyPart::kNeck ||
                  *p == BodyPart::kHead || *p == BodyPart::kJaw || *p == BodyPart::kTongue);
      }
      if (limb.named_side || (!axial_name && HasMirror(limb))) {
        for (int j : limb.joints) limb_of_[j] = static_cast<int>(limbs_.size());
        limbs_.push_back(std::move(limb));
        continue;
      }
    }
    FindLimbs(c);
  }
}

void Analysis::ClassifyLimbs() {
  // Ground targets: single leaf joints at ground level hanging off the trunk (IK foot bones
  // the animation plants on the floor), matched to the nearest limb of the same side.
  const double ground_band = ground_ + opt_.ground_tolerance * height_;
  for (Limb& limb : limbs_) {
    limb.lowest_y = subtree_low_[limb.top];
    limb.reaches_ground = limb.lowest_y <= ground_band;
    const int j = limb.top;
    // A foot-named bone hanging off the root is a target wherever the rest pose puts it.
    limb.ground_target = limb.joints.size() == 1 && children_[j].empty() && sk_.parents[j] == 0 &&
                         names_[j].limb != LimbWord::kArm &&
                         (names_[j].ground_word || (!names_[j].part && pos_[j].y() <= ground_band));
  }
  for (size_t t = 0; t < limbs_.size(); ++t) {
    Limb& target = limbs_[t];
    if (!target.ground_target) continue;
    double best = 1e300;
    for (size_t i = 0; i < limbs_.size(); ++i) {
      const Limb& limb = limbs_[i];
      if (limb.ground_target || limb.side != target.side) continue;
      for (int j : limb.joints) {
        const double d = (pos_[j] - pos_[target.top]).norm();
        if (d < best) {
          best = d;
          target.target_of = static_cast<int>(i);
        }
      }
    }
    if (target.target_of >= 0) limbs_[target.target_of].reaches_ground = true;
  }

  // Name votes per limb.
  struct Votes {
    int arm = 0, leg = 0, front = 0, hind = 0;
    std::map<BodyPart, int> parts;
  };
  std::vector<Votes> votes(limbs_.size());
  for (size_t i = 0; i < limbs_.size(); ++i) {
    for (int j : limbs_[i].joints) {
      const NameInfo& n = names_[j];
      if (n.limb == LimbWord::kArm) ++votes[i].arm;
      if (n.limb == LimbWord::kLeg) ++votes[i].leg;
      if (n.front_back > 0) ++votes[i].front;
      if (n.front_back < 0) ++votes[i].hind;
      if (n.part && *n.part != BodyPart::kSpine && *n.part != BodyPart::kHead &&
          *n.part != BodyPart::kNeck) {
        ++votes[i].parts[*n.part];
      }
    }
  }
  const Eigen::Vector3d extent_hint(0, 0, 0);
  (void)extent_hint;
  std::vector<int> legs, arms, open;
  for (size_t i = 0; i < limbs_.size(); ++i) {
    Limb& limb = limbs_[i];
    if (limb.ground_target) continue;
    const Votes& v = votes[i];
    int special_votes = 0;
    BodyPart special = BodyPart::kAppendage;
    for (const auto& [part, count] : v.parts) {
      if (count > special_votes) {
        special_votes = count;
        special = part;
      }
    }
    if (special_votes > 0 && special_votes >= std::max(v.arm, v.leg)) {
      limb.part = special;
    } else if (v.leg > v.arm) {
      legs.push_back(static_cast<int>(i));
    } else if (v.arm > 0) {
      arms.push_back(static_cast<int>(i));
    } else {
      open.push_back(static_cast<int>(i));
    }
  }
  // Unnamed limbs: a chain that reaches the ground is a leg (a single joint there is more
  // likely a fin or a claw of a body lying on the ground).
  for (auto it = open.begin(); it != open.end();) {
    if (limbs_[*it].reaches_ground && limbs_[*it].joints.size() >= 2) {
      legs.push_back(*it);
      it = open.erase(it);
    } else {
      ++it;
    }
  }
  std::sort(legs.begin(), legs.end());

  // Pairs of legs, front to back by where each leg leaves the trunk.
  auto attach_z = [&](int i) { return pos_[limbs_[i].top].z(); };
  std::vector<int> left, right;
  for (int i : legs) (limbs_[i].side > 0 ? left : right).push_back(i);
  auto front_first = [&](int a, int b) {
    if (attach_z(a) != attach_z(b)) return attach_z(a) > attach_z(b);
    return a < b;
  };
  std::sort(left.begin(), left.end(), front_first);
  std::sort(right.begin(), right.end(), front_first);
  const int pairs = static_cast<int>(std::max(left.size(), right.size()));
  auto rank_of = [&](int i) {
    const auto& side = limbs_[i].side > 0 ? left : right;
    const int rank = static_cast<int>(std::find(side.begin(), side.end(), i) - side.begin());
    // With unequal counts, scale the rank onto the longer side's pairs.
    if (side.size() < static_cast<size_t>(pairs) && side.size() > 1) {
      return static_cast<int>(std::lround(rank * (pairs - 1.0) / (side.size() - 1.0)));
    }
    return rank;
  };
  bool names_tell_front_back = pairs == 2;
  for (int i : legs) names_tell_front_back &= votes[i].front != votes[i].hind;
  for (int i : legs) {
    Limb& limb = limbs_[i];
    if (pairs >= 3) {
      limb.part = BodyPart::kLegPair;
      limb.pair = rank_of(i) + 1;
    } else if (pairs == 2) {
      const bool front = names_tell_front_back ? votes[i].front > votes[i].hind : rank_of(i) == 0;
      limb.part = front ? BodyPart::kFrontLeg : BodyPart::kHindLeg;
    } else {
      limb.part = votes[i].front > votes[i].hind ? BodyPart::kFrontLeg : BodyPart::kHindLeg;
    }
  }
  // Front legs that stay off the ground while the hind legs carry the body are arms.
  if (pairs == 2) {
    bool front_down = false, hind_down = false;
    for (int i : legs) {
      (limbs_[i].part == BodyPart::kFrontLeg ? front_down : hind_down) |= limbs_[i].reaches_ground;
    }
    if (!front_down && hind_down) {
      for (int i : legs) {
        if (limbs_[i].part == BodyPart::kFrontLeg) limbs_[i].part = BodyPart::kArm;
      }
    }
  }
  for (int i : arms) limbs_[i].part = BodyPart::kArm;
  // Unnamed limbs off the ground: arms of a body that stands on one pair of legs, fins of a
  // long body without legs, otherwise plain appendages.
  const double z_extent = [&] {
    double lo = pos_[0].z(), hi = pos_[0].z();
    for (const auto& p : pos_) {
      lo = std::min(lo, p.z());
      hi = std::max(hi, p.z());
    }
    return hi - lo;
  }();
  for (int i : open) {
    Limb& limb = limbs_[i];
    if (pairs == 1) {
      limb.part = BodyPart::kArm;
    } else if (pairs == 0 && arms.empty() && z_extent > 1.5 * height_) {
      limb.part = BodyPart::kFin;
    } else {
      limb.part = BodyPart::kAppendage;
    }
  }
  for (Limb& target : limbs_) {
    if (!target.ground_target) continue;
    if (target.target_of >= 0) {
      target.part = limbs_[target.target_of].part;
      target.pair = limbs_[target.target_of].pair;
    } else {
      target.part = BodyPart::kAppendage;
    }
  }
  bool has_walking_or_arms = !arms.empty() || !legs.empty();
  for (int i : open) has_walking_or_arms |= limbs_[i].part == BodyPart::kArm;
  limbless_ = !has_walking_or_arms;
}

void Analysis::LabelAxial() {
  std::vector<int> axial;
  for (int j = 0; j < num_; ++j) {
    if (limb_of_[j] < 0) axial.push_back(j);
  }
  // The head: the shallowest trunk joint named "head" (then "face"/"skull"), else the trunk
  // end farthest forward and up.
  for (bool literal : {true, false}) {
    for (int j : axial) {
      if (head_ < 0 && names_[j].part == BodyPart::kHead && (!literal || names_[j].head_word)) {
        head_ = j;
      }
    }
  }
  if (head_ < 0) {
    double best = -1e300;
    for (int j : axial) {
      if (j == 0) continue;
      bool leaf = true;
      for (int c : children_[j]) leaf &= limb_of_[c] >= 0;
      if (!leaf || names_[j].part) continue;
      const double score = (pos_[j].z() - pos_[0].z()) + (pos_[j].y() - pos_[0].y());
      if (score > best) {
        best = score;
        head_ = j;
      }
    }
  }
  std::vector<bool> on_path(num_, false);
  for (int j = head_; j > 0; j = sk_.parents[j]) on_path[j] = true;
  // The last path joint that carries front limbs, arms or wings: the neck starts after it.
  int shoulder = -1;
  for (const Limb& limb : limbs_) {
    const int a = sk_.parents[limb.top];
    const bool carrier = limb.part == BodyPart::kArm || limb.part == BodyPart::kFrontLeg ||
                         limb.part == BodyPart::kLegPair || limb.part == BodyPart::kWing;
    if (carrier && a >= 0 && on_path[a] && a != head_ && (shoulder < 0 || a > shoulder)) {
      shoulder = a;
    }
  }
  const Eigen::Vector3d head_pos = head_ >= 0 ? pos_[head_] : pos_[0];
  for (int j : axial) {
    JointDescription& d = out_[j];
    d.side = names_[j].side > 0 ? JointSide::kLeft
                                : (names_[j].side < 0 ? JointSide::kRight : JointSide::kCenter);
    if (j == 0) {
      d.part = BodyPart::kRoot;
      continue;
    }
    if (j == head_) {
      d.part = BodyPart::kHead;
      continue;
    }
    const int parent = sk_.parents[j];
    const BodyPart parent_part = out_[parent].part;
    if (names_[j].part) {
      d.part = *names_[j].part;
      // An abdomen that hangs off the head path and runs backward is a rear body segment
      // (insects, spiders), which moves like a tail; on the path it is a spine segment.
      const auto& tk = names_[j].tokens;
      if (d.part == BodyPart::kSpine && !on_path[j] &&
          std::find(tk.begin(), tk.end(), "abdomen") != tk.end() &&
          pos_[j].z() < pos_[parent].z()) {
        d.part = BodyPart::kTail;
      }
      continue;
    }
    if (limb_of_[parent] < 0 &&
        (parent_part == BodyPart::kTail || parent_part == BodyPart::kJaw ||
         parent_part == BodyPart::kTongue || parent_part == BodyPart::kEar ||
         parent_part == BodyPart::kFin || parent_part == BodyPart::kWing ||
         parent_part == BodyPart::kSoftTissue)) {
      d.part = parent_part;
      continue;
    }
    if (on_path[j]) {
      d.part = (shoulder >= 0 && j > shoulder) ? BodyPart::kNeck : BodyPart::kSpine;
      continue;
    }
    // Off the head path: below the head is a jaw, above it part of the head; a branch that
    // runs backward is a tail; anything else is a trunk branch.
    int under_head = j;
    while (under_head > 0 && under_head != head_) under_head = sk_.parents[under_head];
    if (head_ > 0 && under_head == head_) {
      d.part = pos_[j].y() < head_pos.y() ? BodyPart::kJaw : BodyPart::kHead;
      continue;
    }
    int a = parent;
    while (a > 0 && !on_path[a]) a = sk_.parents[a];
    double end_z = pos_[j].z();
    for (int s : subtree_[j]) end_z = std::min(end_z, pos_[s].z());
    d.part = end_z < pos_[a].z() - 0.05 * size_ ? BodyPart::kTail : BodyPart::kSpine;
  }
}

// Level of joint `i` in a chain of `n` joints of a trunk part or a simple appendage.
ChainLevel RunLevel(int i, int n) {
  if (n <= 1 || i == 0) return ChainLevel::kBase;
  if (i >= n - 1) return ChainLevel::kTip;
  if (n == 3) return ChainLevel::kMiddle;
  if (i == 1) return ChainLevel::kProximal;
  if (i == n - 2) return ChainLevel::kDistal;
  return ChainLevel::kMiddle;
}

// Chains of one part (tail, ear, tongue...): position counted in same-part ancestors, length
// = that count plus the deepest same-part descendant run.
void Analysis::AssignRunLevels(BodyPart part, bool within_limbs) {
  std::vector<int> index(num_, -1), below(num_, 0);
  for (int j = 0; j < num_; ++j) {
    if (out_[j].part != part || (limb_of_[j] >= 0) != within_limbs) continue;
    const int p = sk_.parents[j];
    index[j] = (p >= 0 && index[p] >= 0 && limb_of_[p] == limb_of_[j]) ? index[p] + 1 : 0;
  }
  for (int j = num_ - 1; j > 0; --j) {
    const int p = sk_.parents[j];
    if (index[j] >= 0 && index[p] >= 0 && limb_of_[p] == limb_of_[j]) {
      below[p] = std::max(below[p], below[j] + 1);
    }
  }
  // Every joint of a run gets the run's full length: walk down from each run start.
  std::vector<int> length(num_, 0);
  for (int j = 0; j < num_; ++j) {
    if (index[j] < 0) continue;
    const int p = sk_.parents[j];
    length[j] = index[j] == 0 ? below[j] + 1 : std::max(length[p], index[j] + below[j] + 1);
  }
  for (int j = 0; j < num_; ++j) {
    if (index[j] >= 0) out_[j].level = RunLevel(index[j], length[j]);
  }
}

// Trunk parts (spine, neck): the level is the fraction of same-part ancestors.
void Analysis::AssignChainLevels(BodyPart part) {
  std::vector<int> depth(num_, -1);
  int deepest = 0;
  for (int j = 0; j < num_; ++j) {
    if (out_[j].part != part || limb_of_[j] >= 0) continue;
    int k = 0;
    for (int a = sk_.parents[j]; a >= 0; a = sk_.parents[a]) k += out_[a].part == part;
    depth[j] = k;
    deepest = std::max(deepest, k);
  }
  for (int j = 0; j < num_; ++j) {
    if (depth[j] < 0) continue;
    ChainLevel level = ChainLevel::kBase;
    if (depth[j] > 0) {
      const double f = static_cast<double>(depth[j]) / deepest;
      level = f <= 1.0 / 3 ? ChainLevel::kProximal
                           : (f <= 2.0 / 3 ? ChainLevel::kMiddle : ChainLevel::kDistal);
    }
    out_[j].level = level;
  }
}

// Main chain of a limb: from the top, follow the child that is no helper or digit and leads to
// the longest chain; stop at a joint that fans out into three or more (a hand with fingers).
std::vector<int> Analysis::MainChain(const Limb& limb) const {
  std::vector<int> height(num_, 0);
  for (int j = num_ - 1; j > 0; --j) {
    height[sk_.parents[j]] = std::max(height[sk_.parents[j]], height[j] + 1);
  }
  std::vector<int> chain = {limb.top};
  for (;;) {
    const int j = chain.back();
    std::vector<int> next;
    for (int c : children_[j]) {
      if (!names_[c].helper) next.push_back(c);
    }
    if (next.empty() || next.size() >= 3) break;
    int best = next[0];
    for (int c : next) {
      const bool c_digit = names_[c].digit, b_digit = names_[best].digit;
      if ((c_digit != b_digit && !c_digit) || (c_digit == b_digit && height[c] > height[best])) {
        best = c;
      }
    }
    chain.push_back(best);
  }
  return chain;
}

// The first segment of the chain looks like a girdle bone (clavicle, hip joint): short before
// a long segment, or running sideways before a segment that does not.
bool Analysis::GirdleShaped(const std::vector<int>& chain) const {
  if (chain.size() < 3) return false;
  const Eigen::Vector3d first = pos_[chain[1]] - pos_[chain[0]];
  const Eigen::Vector3d second = pos_[chain[2]] - pos_[chain[1]];
  auto sideways = [](const Eigen::Vector3d& v) { return std::abs(v.x()) >= 0.7 * v.norm(); };
  return first.norm() < 0.6 * second.norm() || (sideways(first) && !sideways(second));
}

void Analysis::AssignLimbLevels(const Limb& limb, const std::vector<int>& chain, bool girdle) {
  const int n = static_cast<int>(chain.size());
  int distal = -1;
  for (int i = 0; i < n && distal < 0; ++i) {
    if (names_[chain[i]].level == ChainLevel::kDistal) distal = i;
  }
  // A digit on the main chain ends it: the joint before it is the distal one.
  for (int i = 1; i < n && distal < 0; ++i) {
    if (names_[chain[i]].digit) distal = i - 1;
  }
  bool distal_below = false;  // distal-named joints fan out after the chain (palms)
  if (distal < 0) {
    for (int c : children_[chain.back()]) {
      distal_below |= names_[c].level == ChainLevel::kDistal && !names_[c].digit;
    }
  }
  if (distal < 0 && !distal_below) {
    distal = n - 1;
    // A short last segment after a long one is a toe or a claw beyond the distal joint.
    if (n >= 4) {
      const double last = (pos_[chain[n - 1]] - pos_[chain[n - 2]]).norm();
      const double before = (pos_[chain[n - 2]] - pos_[chain[n - 3]]).norm();
      if (last < 0.5 * before) distal = n - 2;
    }
  }
  const int end = distal >= 0 ? distal : n;  // joints before `end` are base..middle
  std::vector<ChainLevel> levels(n, ChainLevel::kMiddle);
  for (int i = 0; i < n; ++i) {
    const auto& hint = names_[chain[i]].level;
    if (distal >= 0 && i > distal) {
      levels[i] = ChainLevel::kTip;
    } else if (i == distal) {
      levels[i] = ChainLevel::kDistal;
    } else if (i == 0) {
      // The base is a girdle bone: named so, or shaped so (decided per limb family).
      if (hint && *hint < ChainLevel::kDistal) {
        levels[i] = *hint;
      } else {
        levels[i] = girdle ? ChainLevel::kBase : ChainLevel::kProximal;
      }
    } else if (hint && *hint > ChainLevel::kBase && *hint < ChainLevel::kDistal) {
      levels[i] = *hint;
    } else {
      levels[i] =
          levels[i - 1] < ChainLevel::kProximal ? ChainLevel::kProximal : ChainLevel::kMiddle;
    }
    // Along the chain the level never goes back, and only one joint is proximal.
    if (i > 0 && i < end && levels[i] <= levels[i - 1] && levels[i - 1] >= ChainLevel::kProximal) {
      levels[i] = ChainLevel::kMiddle;
    }
    if (i > 0 && i < end && levels[i] < levels[i - 1]) levels[i] = levels[i - 1];
  }
  std::vector<bool> on_chain(num_, false);
  for (int i = 0; i < n; ++i) {
    on_chain[chain[i]] = true;
    out_[chain[i]].level = levels[i];
    out_[chain[i]].segment = names_[chain[i]].digit && levels[i] == ChainLevel::kTip
                                 ? LimbSegment::kDigit
                                 : LimbSegment::kMain;
  }
  // Off the main chain: helpers take their parent's level; named hand or foot parts keep
  // their word; everything past the distal joint is a digit.
  for (int j : limb.joints) {
    if (on_chain[j]) continue;
    const int p = sk_.parents[j];
    JointDescription& d = out_[j];
    if (names_[j].helper) {
      d.segment = LimbSegment::kHelper;
      d.level = out_[p].level;
    } else if (names_[j].level == ChainLevel::kDistal && !names_[j].digit &&
               out_[p].level < ChainLevel::kDistal) {
      d.segment = LimbSegment::kMain;
      d.level = ChainLevel::kDistal;
    } else {
      d.segment = LimbSegment::kDigit;
      d.level = ChainLevel::kTip;
    }
  }
  // Digits: which one (from the names, inherited along the digit's chain) and where along it.
  std::vector<int> index(num_, -1), below(num_, 0);
  for (int j : limb.joints) {
    JointDescription& d = out_[j];
    if (d.segment != LimbSegment::kDigit) continue;
    const int p = sk_.parents[j];
    const bool continues =
        p >= 0 && out_[p].segment == LimbSegment::kDigit && limb_of_[p] == limb_of_[j];
    d.digit = names_[j].digit_index ? names_[j].digit_index : (continues ? out_[p].digit : 0);
    index[j] = continues && out_[p].digit == d.digit ? index[p] + 1 : 0;
  }
  for (auto it = limb.joints.rbegin(); it != limb.joints.rend(); ++it) {
    const int j = *it, p = sk_.parents[j];
    if (index[j] > 0) below[p] = std::max(below[p], below[j] + 1);
  }
  std::vector<int> length(num_, 0);
  for (int j : limb.joints) {
    if (index[j] < 0) continue;
    length[j] = index[j] == 0 ? below[j] + 1 : length[sk_.parents[j]];
    out_[j].level = length[j] <= 1 ? ChainLevel::kTip : RunLevel(index[j], length[j]);
    // Digits read base, middle, tip.
    if (out_[j].level == ChainLevel::kProximal || out_[j].level == ChainLevel::kDistal) {
      out_[j].level = ChainLevel::kMiddle;
    }
  }
}

std::string Analysis::Role(int j) const {
  const JointDescription& d = out_[j];
  const bool leg =
      d.part == BodyPart::kFrontLeg || d.part == BodyPart::kHindLeg || d.part == BodyPart::kLegPair;
  if (d.segment == LimbSegment::kGroundTarget) {
    return "it marks where the limb's end meets the ground";
  }
  if (d.segment == LimbSegment::kHelper) return "it spreads the twist of the limb";
  switch (d.part) {
    case BodyPart::kRoot:
      return "it carries the position and heading of the whole body";
    case BodyPart::kSpine:
      if (limbless_) return "it bends in waves to move the body forward";
      if (carries_front_[j]) return "it carries the front limbs and turns the chest";
      if (carries_hind_[j]) return "it links the hind limbs to the trunk";
      return "it bends and twists the trunk";
    case BodyPart::kNeck:
      return "it raises, lowers and turns the head";
    case BodyPart::kHead:
      return "it aims the face and looks around";
    case BodyPart::kJaw:
      return "it opens and closes the mouth";
    case BodyPart::kTongue:
      return "it reaches out of the mouth";
    case BodyPart::kEye:
      return "it aims the gaze";
    case BodyPart::kEar:
      return "it turns to catch sounds";
    case BodyPart::kTail:
      if (limbless_) return "it sweeps side to side to drive the body forward";
      if (d.level == ChainLevel::kBase) return "it lifts and swings the tail";
      return "it swings behind the body to balance it";
    case BodyPart::kArm:
      if (d.segment == LimbSegment::kDigit) {
        return d.digit == 1 ? "it opposes the other digits to grip" : "it curls to grip objects";
      }
      switch (d.level) {
        case ChainLevel::kBase:
          return "it shifts the limb's attachment on the trunk";
        case ChainLevel::kProximal:
          return "it raises and swings the limb";
        case ChainLevel::kMiddle:
          return "it bends the limb to reach";
        case ChainLevel::kDistal:
          return "it reaches and grasps";
        case ChainLevel::kTip:
          return "it grips objects";
      }
      break;
    case BodyPart::kWing:
      return "it flaps to lift the body in flight";
    case BodyPart::kFin:
      return "it steers and stabilizes the body while swimming";
    case BodyPart::kSoftTissue:
      return "it follows the trunk's motion with a delay";
    case BodyPart::kAppendage:
      return "it moves with the body";
    default:
      break;
  }
  if (leg) {
    if (d.segment == LimbSegment::kDigit) return "it spreads to grip the ground";
    switch (d.level) {
      case ChainLevel::kBase:
        return "it links the limb to the trunk and carries the body's weight";
      case ChainLevel::kProximal:
        return "it swings the limb forward and back to step";
      case ChainLevel::kMiddle:
        return "it bends to lift the limb and push off";
      case ChainLevel::kDistal:
        return "it touches the ground during locomotion";
      case ChainLevel::kTip:
        return "it pushes off the ground at each step";
    }
  }
  return "it moves with the body";
}

std::vector<JointDescription> Analysis::Run() {
  Measure();
  out_.assign(num_, JointDescription());
  limb_of_.assign(num_, -1);
  FindLimbs(0);
  ClassifyLimbs();
  for (const Limb& limb : limbs_) {
    for (int j : limb.joints) {
      JointDescription& d = out_[j];
      d.side = limb.side > 0 ? JointSide::kLeft : JointSide::kRight;
      d.name_conflicts_with_side = names_[j].side != 0 && names_[j].side != limb.side;
      d.part = limb.part;
      d.pair = limb.pair;
    }
  }
  LabelAxial();
  carries_front_.assign(num_, false);
  carries_hind_.assign(num_, false);
  for (const Limb& limb : limbs_) {
    const int a = sk_.parents[limb.top];
    if (limb.ground_target || a < 0) continue;
    const BodyPart p = limb.part;
    if (p == BodyPart::kArm || p == BodyPart::kFrontLeg || p == BodyPart::kWing ||
        (p == BodyPart::kLegPair && limb.pair == 1)) {
      carries_front_[a] = true;
    }
    if (p == BodyPart::kHindLeg || p == BodyPart::kLegPair) carries_hind_[a] = true;
  }
  // Whether limbs start with a girdle bone is voted per family (both arms, both hind legs,
  // one pair of legs), so a pose that differs left and right cannot make them read apart.
  std::vector<std::vector<int>> chains(limbs_.size());
  std::map<std::pair<BodyPart, int>, std::pair<int, int>> girdle_votes;  // yes, all
  auto is_walking_limb = [](BodyPart p) {
    return p == BodyPart::kArm || p == BodyPart::kFrontLeg || p == BodyPart::kHindLeg ||
           p == BodyPart::kLegPair;
  };
  for (size_t i = 0; i < limbs_.size(); ++i) {
    if (limbs_[i].ground_target || !is_walking_limb(limbs_[i].part)) continue;
    chains[i] = MainChain(limbs_[i]);
    auto& votes = girdle_votes[{limbs_[i].part, limbs_[i].pair}];
    votes.first += GirdleShaped(chains[i]);
    ++votes.second;
  }
  for (size_t i = 0; i < limbs_.size(); ++i) {
    const Limb& limb = limbs_[i];
    if (limb.ground_target) {
      out_[limb.top].segment = LimbSegment::kGroundTarget;
      out_[limb.top].level = ChainLevel::kTip;
    } else if (is_walking_limb(limb.part)) {
      const auto& votes = girdle_votes[{limb.part, limb.pair}];
      AssignLimbLevels(limb, chains[i], 2 * votes.first >= votes.second);
    }
  }
  for (BodyPart p :
       {BodyPart::kTail, BodyPart::kTongue, BodyPart::kJaw, BodyPart::kEar, BodyPart::kEye,
        BodyPart::kWing, BodyPart::kFin, BodyPart::kSoftTissue, BodyPart::kAppendage}) {
    AssignRunLevels(p, false);
    AssignRunLevels(p, true);
  }
  AssignChainLevels(BodyPart::kSpine);
  AssignChainLevels(BodyPart::kNeck);
  for (int j = 0; j < num_; ++j) {
    if (out_[j].part == BodyPart::kRoot) out_[j].level = ChainLevel::kBase;
    if (out_[j].part == BodyPart::kHead) out_[j].level = ChainLevel::kTip;
  }
  for (int j = 0; j < num_; ++j) {
    out_[j].role = Role(j);
    out_[j].text = ComposeDescriptionText(out_[j]);
  }
  return out_;
}

const char* Ordinal(int n) {
  static const char* kWords[] = {"first", "second", "third",   "fourth",
                                 "fifth", "sixth",  "seventh", "eighth"};
  return n >= 1 && n <= 8 ? kWords[n - 1] : nullptr;
}

std::string LimbNoun(const JointDescription& d) {
  switch (d.part) {
    case BodyPart::kArm:
      return "front limb (arm)";
    case BodyPart::kFrontLeg:
      return "front limb (foreleg)";
    case BodyPart::kHindLeg:
      return "hind limb (leg)";
    case BodyPart::kLegPair: {
      const char* ord = Ordinal(d.pair);
      return ord ? std::string("leg of the ") + ord + " pair"
                 : "leg of pair " + std::to_string(d.pair);
    }
    default:
      return "";
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Words
// ---------------------------------------------------------------------------------------------

const char* JointSideName(JointSide side) {
  switch (side) {
    case JointSide::kLeft:
      return "left";
    case JointSide::kRight:
      return "right";
    case JointSide::kCenter:
      return "center";
  }
  return "center";
}

const char* BodyPartName(BodyPart part) {
  switch (part) {
    case BodyPart::kRoot:
      return "root";
    case BodyPart::kSpine:
      return "spine";
    case BodyPart::kNeck:
      return "neck";
    case BodyPart::kHead:
      return "head";
    case BodyPart::kJaw:
      return "jaw";
    case BodyPart::kTongue:
      return "tongue";
    case BodyPart::kEye:
      return "eye";
    case BodyPart::kEar:
      return "ear";
    case BodyPart::kTail:
      return "tail";
    case BodyPart::kArm:
      return "arm";
    case BodyPart::kFrontLeg:
      return "front leg";
    case BodyPart::kHindLeg:
      return "hind leg";
    case BodyPart::kLegPair:
      return "leg pair";
    case BodyPart::kWing:
      return "wing";
    case BodyPart::kFin:
      return "fin";
    case BodyPart::kSoftTissue:
      return "soft tissue";
    case BodyPart::kAppendage:
      return "appendage";
  }
  return "appendage";
}

const char* ChainLevelName(ChainLevel level) {
  switch (level) {
    case ChainLevel::kBase:
      return "base";
    case ChainLevel::kProximal:
      return "proximal";
    case ChainLevel::kMiddle:
      return "middle";
    case ChainLevel::kDistal:
      return "distal";
    case ChainLevel::kTip:
      return "tip";
  }
  return "middle";
}

const char* LimbSegmentName(LimbSegment segment) {
  switch (segment) {
    case LimbSegment::kMain:
      return "main";
    case LimbSegment::kDigit:
      return "digit";
    case LimbSegment::kHelper:
      return "helper";
    case LimbSegment::kGroundTarget:
      return "ground target";
  }
  return "main";
}

namespace {
template <typename Enum, int N>
std::optional<Enum> ParseByName(const std::string& word, const char* (*name)(Enum)) {
  for (int i = 0; i < N; ++i) {
    if (word == name(static_cast<Enum>(i))) return static_cast<Enum>(i);
  }
  return std::nullopt;
}
}  // namespace

std::optional<JointSide> ParseJointSide(const std::string& w) {
  return ParseByName<JointSide, 3>(w, JointSideName);
}
std::optional<BodyPart> ParseBodyPart(const std::string& w) {
  return ParseByName<BodyPart, static_cast<int>(BodyPart::kAppendage) + 1>(w, BodyPartName);
}
std::optional<ChainLevel> ParseChainLevel(const std::string& w) {
  return ParseByName<ChainLevel, 5>(w, ChainLevelName);
}
std::optional<LimbSegment> ParseLimbSegment(const std::string& w) {
  return ParseByName<LimbSegment, 4>(w, LimbSegmentName);
}

std::string ComposeDescriptionText(const JointDescription& d) {
  const std::string side = JointSideName(d.side);
  const std::string where =
      d.side == JointSide::kCenter ? "on the body's center line" : "on the " + side + " side";
  const std::string level = ChainLevelName(d.level);
  const std::string limb = LimbNoun(d);
  std::string subject;
  if (!limb.empty()) {
    const std::string owner = (d.side == JointSide::kCenter ? "center " : side + " ") + limb;
    switch (d.segment) {
      case LimbSegment::kMain:
        subject = level + " segment of the " + owner;
        break;
      case LimbSegment::kDigit:
        if (d.digit >= 1 && d.digit <= 5) {
          const char* at = d.level == ChainLevel::kBase
                               ? "base"
                               : (d.level == ChainLevel::kTip ? "tip" : "middle");
          subject = std::string(at) + " of the " + Ordinal(d.digit) + " digit of the " + owner;
        } else {
          subject = "digit at the end of the " + owner;
        }
        break;
      case LimbSegment::kHelper:
        subject = "twist helper in the " + level + " segment of the " + owner;
        break;
      case LimbSegment::kGroundTarget:
        subject = "ground contact target of the " + owner;
        break;
    }
    return subject + ", " + d.role;
  }
  const std::string owner_side = d.side == JointSide::kCenter ? "" : side + " ";
  auto run = [&](const std::string& bare_noun) {
    const std::string noun = owner_side + bare_noun;
    switch (d.level) {
      case ChainLevel::kBase:
        return "base of the " + noun;
      case ChainLevel::kTip:
        return "tip of the " + noun;
      default:
        return level + " segment of the " + noun;
    }
  };
  switch (d.part) {
    case BodyPart::kRoot:
      subject = "root of the skeleton";
      break;
    case BodyPart::kSpine: {
      static const char* kSpine[] = {"base of the spine", "lower segment of the spine",
                                     "middle segment of the spine", "upper segment of the spine",
                                     "top of the spine"};
      subject = kSpine[static_cast<int>(d.level)];
      break;
    }
    case BodyPart::kNeck: {
      static const char* kNeck[] = {"base of the neck", "lower segment of the neck",
                                    "middle segment of the neck", "upper segment of the neck",
                                    "top of the neck"};
      subject = kNeck[static_cast<int>(d.level)];
      break;
    }
    case BodyPart::kHead:
      subject = "head";
      break;
    case BodyPart::kJaw:
      subject = run("jaw");
      break;
    case BodyPart::kTongue:
      subject = run("tongue");
      break;
    case BodyPart::kEye:
      subject = owner_side + "eye";
      break;
    case BodyPart::kEar:
      subject = run("ear");
      break;
    case BodyPart::kTail:
      subject = run("tail");
      break;
    case BodyPart::kWing:
      subject = run("wing");
      break;
    case BodyPart::kFin:
      subject = run("fin");
      break;
    case BodyPart::kSoftTissue:
      subject = owner_side + "soft-tissue joint of the trunk";
      break;
    default:
      subject = d.segment == LimbSegment::kGroundTarget ? owner_side + "ground contact target"
                                                        : run("appendage");
      break;
  }
  if (d.side != JointSide::kCenter) {
    switch (d.part) {
      case BodyPart::kRoot:
      case BodyPart::kSpine:
      case BodyPart::kNeck:
      case BodyPart::kHead:
        return subject + ", " + where + ", " + d.role;
      default:
        return subject + ", " + d.role;  // "tip of the left ear": the side is in the noun
    }
  }
  return subject + ", " + where + ", " + d.role;
}

Result<std::vector<JointDescription>> DescribeJoints(
    const Skeleton& skeleton, const std::vector<Eigen::Vector3d>& joint_positions,
    const std::vector<Eigen::Vector3d>& end_site_positions, const DescriberOptions& options) {
  const int joints = skeleton.num_joints();
  if (static_cast<int>(joint_positions.size()) != joints) {
    return Status::Error("DescribeJoints: " + std::to_string(joints) + " joints but " +
                         std::to_string(joint_positions.size()) + " rest positions");
  }
  if (!end_site_positions.empty() && end_site_positions.size() != skeleton.end_sites.size()) {
    return Status::Error("DescribeJoints: " + std::to_string(skeleton.end_sites.size()) +
                         " End Sites but " + std::to_string(end_site_positions.size()) +
                         " End Site positions");
  }
  if (static_cast<int>(skeleton.parents.size()) != joints || joints == 0) {
    return Status::Error("DescribeJoints: skeleton has no joints or a parent list of another size");
  }
  for (int j = 1; j < joints; ++j) {
    if (skeleton.parents[j] < 0 || skeleton.parents[j] >= j) {
      return Status::Error("DescribeJoints: joint '" + skeleton.names[j] +
                           "' has a parent that does not come before it");
    }
  }
  for (int j = 0; j < joints; ++j) {
    if (!joint_positions[j].allFinite()) {
      return Status::Error("DescribeJoints: rest position of joint '" + skeleton.names[j] +
                           "' is not finite");
    }
  }
  for (const Eigen::Vector3d& p : end_site_positions) {
    if (!p.allFinite()) return Status::Error("DescribeJoints: an End Site position is not finite");
  }
  Analysis analysis(skeleton, joint_positions, end_site_positions, options);
  return analysis.Run();
}

// ---------------------------------------------------------------------------------------------
// YAML overrides
// ---------------------------------------------------------------------------------------------

namespace {

std::string At(const std::string& source, const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  return mark.line >= 0 ? source + ":" + std::to_string(mark.line + 1) : source;
}

Result<JointDescriptionOverride> ParseJointOverride(const YAML::Node& node,
                                                    const std::string& source,
                                                    const std::string& path) {
  JointDescriptionOverride o;
  if (node.IsScalar()) {
    o.text = node.as<std::string>();
    return o;
  }
  if (!node.IsMap()) {
    return Status::Error(At(source, node) + ": " + path +
                         ": expected a sentence or a map of fields");
  }
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    const YAML::Node& value = kv.second;
    const std::string where = At(source, kv.first) + ": " + path + "." + key;
    if (!value.IsScalar()) return Status::Error(where + ": expected a single value");
    const std::string v = value.as<std::string>();
    auto bad = [&](const std::string& expected) {
      return Status::Error(where + ": '" + EscapeForMessage(v) + "' is not " + expected);
    };
    if (key == "text") {
      o.text = v;
    } else if (key == "role") {
      o.role = v;
    } else if (key == "side") {
      if (!(o.side = ParseJointSide(v))) return bad("left, right or center");
    } else if (key == "part") {
      if (!(o.part = ParseBodyPart(v))) return bad("a body part (e.g. arm, hind leg, tail)");
    } else if (key == "level") {
      if (!(o.level = ParseChainLevel(v))) return bad("base, proximal, middle, distal or tip");
    } else if (key == "segment") {
      if (!(o.segment = ParseLimbSegment(v))) return bad("main, digit, helper or ground target");
    } else if (key == "pair" || key == "digit") {
      char* end = nullptr;
      const long n = std::strtol(v.c_str(), &end, 10);
      const long most = key == "pair" ? 1000 : 5;
      if (v.empty() || *end != '\0' || n < 0 || n > most) {
        return bad(key == "pair" ? "a pair number" : "a digit number from 0 to 5");
      }
      (key == "pair" ? o.pair : o.digit) = static_cast<int>(n);
    } else {
      return Status::Error(At(source, kv.first) + ": unknown key '" + EscapeForMessage(path + "." + key, 120) +
                           "' (expected text, side, part, pair, level, segment, digit, role)");
    }
  }
  return o;
}

}  // namespace

Result<DescriptionOverrides> ReadDescriptionOverridesString(const std::string& yaml,
                                                            const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    return Status::Error(source + ":" + std::to_string(e.mark.line + 1) + ": " + YamlErrorText(e));
  }
  DescriptionOverrides out;
  out.source = source;
  if (root.IsNull()) return out;
  if (!root.IsMap()) return Status::Error(At(source, root) + ": expected a map with 'joints'");
  try {
    for (const auto& kv : root) {
      const std::string key = kv.first.as<std::string>();
      if (key == "format") {
        const std::string v = kv.second.as<std::string>();
        if (v != "anyrig-joint-descriptions/1") {
          return Status::Error(At(source, kv.second) + ": format: '" + EscapeForMessage(v) +
                               "' is not anyrig-joint-descriptions/1");
        }
      } else if (key == "rig") {
        // Informative only.
      } else if (key == "joints") {
        if (kv.second.IsNull()) continue;
        if (!kv.second.IsMap()) {
          return Status::Error(At(source, kv.second) + ": joints: expected a map by joint name");
        }
        for (const auto& joint : kv.second) {
          const std::string name = joint.first.as<std::string>();
          if (out.joints.count(name)) {
            return Status::Error(At(source, joint.first) + ": joints." + name + " given twice");
          }
          auto o = ParseJointOverride(joint.second, source, "joints." + name);
          if (!o.ok()) return o.status();
          out.joints[name] = *o;
        }
      } else {
        return Status::Error(At(source, kv.first) + ": unknown key '" + EscapeForMessage(key) +
                             "' (expected format, rig, joints)");
      }
    }
  } catch (const YAML::Exception& e) {
    return Status::Error(source + ":" + std::to_string(e.mark.line + 1) + ": " + YamlErrorText(e));
  }
  return out;
}

Result<DescriptionOverrides> ReadDescriptionOverridesFile(const std::string& path) {
  Result<std::string> text = ReadWholeFile(path);
  if (!text.ok()) return text.status();
  return ReadDescriptionOverridesString(*text, path);
}

Status ApplyDescriptionOverrides(const DescriptionOverrides& overrides, const Skeleton& skeleton,
                                 std::vector<JointDescription>* descriptions) {
  if (static_cast<int>(descriptions->size()) != skeleton.num_joints()) {
    return Status::Error(overrides.source + ": descriptions and skeleton differ in size");
  }
  for (const auto& [name, o] : overrides.joints) {
    if (skeleton.Find(name) < 0) {
      return Status::Error(overrides.source + ": joints." + name +
                           ": the skeleton has no joint of that name");
    }
  }
  for (const auto& [name, o] : overrides.joints) {
    JointDescription& d = (*descriptions)[skeleton.Find(name)];
    if (o.side) d.side = *o.side;
    if (o.part) d.part = *o.part;
    if (o.pair) d.pair = *o.pair;
    if (o.digit) d.digit = *o.digit;
    if (o.level) d.level = *o.level;
    if (o.segment) d.segment = *o.segment;
    if (o.role) d.role = *o.role;
    d.text = o.text ? *o.text : ComposeDescriptionText(d);
  }
  return Status::Ok();
}

std::string WriteDescriptionsYaml(const Skeleton& skeleton,
                                  const std::vector<JointDescription>& descriptions,
                                  const std::string& rig) {
  YAML::Emitter out;
  out << YAML::Comment(
             "anyrig joint descriptions: edit `text` to change a sentence, or delete `text`\n"
             "and edit the fields to have it recomposed; joints left out keep the describer's.")
      << YAML::Newline;
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "anyrig-joint-descriptions/1";
  if (!rig.empty()) out << YAML::Key << "rig" << YAML::Value << rig;
  out << YAML::Key << "joints" << YAML::Value << YAML::BeginMap;
  const size_t n = std::min(descriptions.size(), skeleton.names.size());
  for (size_t j = 0; j < n; ++j) {
    const JointDescription& d = descriptions[j];
    out << YAML::Key << skeleton.names[j] << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "side" << YAML::Value << JointSideName(d.side);
    out << YAML::Key << "part" << YAML::Value << BodyPartName(d.part);
    if (d.part == BodyPart::kLegPair) out << YAML::Key << "pair" << YAML::Value << d.pair;
    out << YAML::Key << "level" << YAML::Value << ChainLevelName(d.level);
    out << YAML::Key << "segment" << YAML::Value << LimbSegmentName(d.segment);
    if (d.segment == LimbSegment::kDigit) out << YAML::Key << "digit" << YAML::Value << d.digit;
    out << YAML::Key << "role" << YAML::Value << YAML::DoubleQuoted << d.role;
    out << YAML::Key << "text" << YAML::Value << YAML::DoubleQuoted << d.text;
    out << YAML::EndMap;
  }
  out << YAML::EndMap << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

Status WriteDescriptionsYamlFile(const std::string& path, const Skeleton& skeleton,
                                 const std::vector<JointDescription>& descriptions,
                                 const std::string& rig) {
  return WriteFileAtomically(path, WriteDescriptionsYaml(skeleton, descriptions, rig));
}

}  // namespace anyrig
