// The joint describer's word tables (skeleton/describer_internal.h): a joint name split into
// words ("mixamorig:LeftUpLeg" -> left up leg) and what they say about side, body part, limb,
// front or hind, chain level, digit, helper and ground target.
#include <cctype>
#include <initializer_list>
#include <set>
#include <string>
#include <vector>

#include "skeleton/describer_internal.h"

namespace anyrig::describer_internal {
namespace {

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

}  // namespace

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

}  // namespace anyrig::describer_internal
