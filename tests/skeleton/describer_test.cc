#include "skeleton/describer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "skeleton/bvh.h"
#include "skeleton/canonical.h"
#include "skeleton/kinematics.h"
#include "skeleton/manifest.h"
#include "skeleton/rig_profile.h"

namespace anyrig {
namespace {

using Eigen::Vector3d;

// Builds a skeleton from (name, parent, world position) rows; offsets follow the positions.
struct RigBuilder {
  Skeleton skeleton;
  std::vector<Vector3d> positions;

  int Add(const std::string& name, int parent, const Vector3d& p) {
    skeleton.names.push_back(name);
    skeleton.parents.push_back(parent);
    skeleton.offsets.push_back(parent < 0 ? p : Vector3d(p - positions[parent]));
    skeleton.channels.push_back({Channel::kZrotation, Channel::kXrotation, Channel::kYrotation});
    positions.push_back(p);
    return static_cast<int>(positions.size()) - 1;
  }
  // A chain of joints through `points`, the first attached to `parent`; returns the last.
  int Chain(const std::string& stem, int parent, const std::vector<Vector3d>& points) {
    for (const Vector3d& p : points) {
      parent = Add(stem + std::to_string(positions.size()), parent, p);
    }
    return parent;
  }
  std::vector<JointDescription> Describe() const {
    auto result = DescribeJoints(skeleton, positions);
    EXPECT_TRUE(result.ok()) << result.status().message();
    return result.ok() ? *result : std::vector<JointDescription>();
  }
};

// An upright two-legged body with arms, every joint named "Bone.NNN" (geometry only).
RigBuilder UnnamedBiped() {
  RigBuilder b;
  const int hips = b.Add("Bone", -1, {0, 1.0, 0});
  const int spine = b.Add("Bone.001", hips, {0, 1.2, 0});
  const int chest = b.Add("Bone.002", spine, {0, 1.4, 0});
  const int neck = b.Add("Bone.003", chest, {0, 1.55, 0});
  b.Add("Bone.004", neck, {0, 1.7, 0.02});
  for (double s : {1.0, -1.0}) {
    int j = b.Add("Bone.0" + std::to_string(b.positions.size()), chest, {0.05 * s, 1.5, 0});
    j = b.Add("Bone.0" + std::to_string(b.positions.size()), j, {0.17 * s, 1.5, 0});
    j = b.Add("Bone.0" + std::to_string(b.positions.size()), j, {0.45 * s, 1.5, 0});
    b.Add("Bone.0" + std::to_string(b.positions.size()), j, {0.7 * s, 1.5, 0});
  }
  for (double s : {1.0, -1.0}) {
    int j = b.Add("Bone.0" + std::to_string(b.positions.size()), hips, {0.1 * s, 0.95, 0});
    j = b.Add("Bone.0" + std::to_string(b.positions.size()), j, {0.1 * s, 0.52, 0.01});
    j = b.Add("Bone.0" + std::to_string(b.positions.size()), j, {0.1 * s, 0.08, 0});
    b.Add("Bone.0" + std::to_string(b.positions.size()), j, {0.1 * s, 0.02, 0.12});
  }
  return b;
}

// A horizontal four-legged body facing +Z with a head, a tail swung to the left, no names.
RigBuilder UnnamedQuadruped() {
  RigBuilder b;
  const int root = b.Add("Bone", -1, {0, 1.0, 0});
  const int back = b.Add("Bone.001", root, {0, 1.0, -0.4});
  const int chest = b.Add("Bone.002", root, {0, 1.0, 0.5});
  const int neck = b.Add("Bone.003", chest, {0, 1.2, 0.7});
  b.Add("Bone.004", neck, {0, 1.35, 0.9});
  b.Chain("Bone.t", back, {{0.05, 1.0, -0.7}, {0.12, 0.95, -1.0}, {0.2, 0.9, -1.3}});
  for (int attach : {chest, back}) {
    for (double s : {1.0, -1.0}) {
      const double z = b.positions[attach].z();
      b.Chain("Bone.x", attach,
              {{0.15 * s, 0.9, z},
               {0.17 * s, 0.5, z + 0.05},
               {0.17 * s, 0.1, z},
               {0.17 * s, 0, z + 0.08}});
    }
  }
  return b;
}

TEST(DescriberTest, OneJointIsTheRoot) {
  RigBuilder b;
  b.Add("Bone", -1, {0, 0, 0});
  const auto d = b.Describe();
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].part, BodyPart::kRoot);
  EXPECT_EQ(d[0].side, JointSide::kCenter);
  EXPECT_NE(d[0].text.find("root of the skeleton"), std::string::npos) << d[0].text;
  EXPECT_NE(d[0].text.find("center"), std::string::npos) << d[0].text;
}

TEST(DescriberTest, SizeMismatchIsAnError) {
  RigBuilder b = UnnamedBiped();
  b.positions.pop_back();
  auto result = DescribeJoints(b.skeleton, b.positions);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("rest positions"), std::string::npos);
  b = UnnamedBiped();
  result = DescribeJoints(b.skeleton, b.positions, {Vector3d::Zero()});
  EXPECT_FALSE(result.ok());
  b.positions[3].y() = std::nan("");
  result = DescribeJoints(b.skeleton, b.positions);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("Bone.003"), std::string::npos);
}

TEST(DescriberTest, UnnamedBipedFromGeometryOnly) {
  const RigBuilder b = UnnamedBiped();
  const auto d = b.Describe();
  EXPECT_EQ(d[0].part, BodyPart::kRoot);
  EXPECT_EQ(d[1].part, BodyPart::kSpine);
  EXPECT_EQ(d[3].part, BodyPart::kNeck);
  EXPECT_EQ(d[4].part, BodyPart::kHead);
  // Left arm 5..8, right arm 9..12, left leg 13..16, right leg 17..20.
  for (int j = 5; j <= 20; ++j) {
    const bool left = (j - 5) % 8 < 4;
    EXPECT_EQ(d[j].side, left ? JointSide::kLeft : JointSide::kRight) << j << ": " << d[j].text;
    EXPECT_EQ(d[j].part, j < 13 ? BodyPart::kArm : BodyPart::kHindLeg) << j << ": " << d[j].text;
    EXPECT_EQ(d[j].text.find(left ? "right" : "left"), std::string::npos) << d[j].text;
  }
  EXPECT_EQ(d[8].level, ChainLevel::kDistal);  // the hand
  EXPECT_EQ(d[8].text, "distal segment of the left front limb (arm), it reaches and grasps");
  EXPECT_EQ(d[15].level, ChainLevel::kDistal);  // the foot; the short toe after it is the tip
  EXPECT_EQ(d[16].level, ChainLevel::kTip);
  EXPECT_NE(d[15].text.find("touches the ground"), std::string::npos) << d[15].text;
  EXPECT_EQ(d[6].level, ChainLevel::kProximal);
  EXPECT_EQ(d[7].level, ChainLevel::kMiddle);
}

TEST(DescriberTest, EngineNamingsReadLikeTheUnnamedRig) {
  // The same biped with Unreal-style and Mixamo-style names: names and geometry agree on every
  // side, part and level (a girdle bone is short, a thigh is not).
  const std::vector<std::string> unreal = {
      "pelvis",     "spine_01",   "spine_02", "neck_01",    "head",       "clavicle_l",
      "upperarm_l", "lowerarm_l", "hand_l",   "clavicle_r", "upperarm_r", "lowerarm_r",
      "hand_r",     "thigh_l",    "calf_l",   "foot_l",     "ball_l",     "thigh_r",
      "calf_r",     "foot_r",     "ball_r"};
  const std::vector<std::string> mixamo = {
      "mixamorig:Hips",          "mixamorig:Spine",       "mixamorig:Spine1",
      "mixamorig:Neck",          "mixamorig:Head",        "mixamorig:LeftShoulder",
      "mixamorig:LeftArm",       "mixamorig:LeftForeArm", "mixamorig:LeftHand",
      "mixamorig:RightShoulder", "mixamorig:RightArm",    "mixamorig:RightForeArm",
      "mixamorig:RightHand",     "mixamorig:LeftUpLeg",   "mixamorig:LeftLeg",
      "mixamorig:LeftFoot",      "mixamorig:LeftToeBase", "mixamorig:RightUpLeg",
      "mixamorig:RightLeg",      "mixamorig:RightFoot",   "mixamorig:RightToeBase"};
  const auto reference = UnnamedBiped().Describe();
  for (const auto& names : {unreal, mixamo}) {
    RigBuilder b = UnnamedBiped();
    ASSERT_EQ(b.skeleton.names.size(), names.size());
    b.skeleton.names = names;
    const auto d = b.Describe();
    for (size_t j = 0; j < d.size(); ++j) {
      EXPECT_EQ(d[j].side, reference[j].side) << names[j] << ": " << d[j].text;
      EXPECT_EQ(d[j].part, reference[j].part) << names[j] << ": " << d[j].text;
      EXPECT_EQ(d[j].level, reference[j].level) << names[j] << ": " << d[j].text;
    }
  }
}

TEST(DescriberTest, UnnamedQuadrupedFrontHindAndSwungTail) {
  const RigBuilder b = UnnamedQuadruped();
  const auto d = b.Describe();
  EXPECT_EQ(d[4].part, BodyPart::kHead);
  for (int j = 5; j <= 7; ++j) {
    // Swung to +x but without a mirror partner: still the tail on the center line.
    EXPECT_EQ(d[j].part, BodyPart::kTail) << j << ": " << d[j].text;
    EXPECT_EQ(d[j].side, JointSide::kCenter) << d[j].text;
  }
  EXPECT_EQ(d[7].level, ChainLevel::kTip);
  // Legs: chest left 8..11, chest right 12..15, back left 16..19, back right 20..23.
  for (int j = 8; j <= 23; ++j) {
    const int leg = (j - 8) / 4;
    EXPECT_EQ(d[j].part, leg < 2 ? BodyPart::kFrontLeg : BodyPart::kHindLeg) << j << d[j].text;
    EXPECT_EQ(d[j].side, leg % 2 == 0 ? JointSide::kLeft : JointSide::kRight) << d[j].text;
  }
  EXPECT_EQ(d[10].text,
            "distal segment of the left front limb (foreleg), it touches the ground during "
            "locomotion");
}

TEST(DescriberTest, EightUnnamedLegsAreNumberedPairsFrontToBack) {
  RigBuilder b;
  const int body = b.Add("b0", -1, {0, 0.5, 0});
  const double zs[] = {-0.3, 0.3, -0.1, 0.1};  // attachment order differs from front-to-back
  for (double z : zs) {
    for (double s : {1.0, -1.0}) {
      b.Chain("b", body, {{0.1 * s, 0.5, z}, {0.5 * s, 0.8, z * 2}, {0.9 * s, 0.0, z * 3}});
    }
  }
  const auto d = b.Describe();
  std::map<int, std::set<JointSide>> sides_by_pair;
  for (size_t j = 1; j < d.size(); ++j) {
    ASSERT_EQ(d[j].part, BodyPart::kLegPair) << d[j].text;
    const double z = b.positions[j - (j - 1) % 3].z();  // the chain's first joint
    const int expected = z > 0.2 ? 1 : (z > 0 ? 2 : (z > -0.2 ? 3 : 4));
    EXPECT_EQ(d[j].pair, expected) << j << ": " << d[j].text;
    sides_by_pair[d[j].pair].insert(d[j].side);
  }
  ASSERT_EQ(sides_by_pair.size(), 4u);
  for (const auto& [pair, sides] : sides_by_pair) EXPECT_EQ(sides.size(), 2u) << pair;
  EXPECT_NE(d[1].text.find("leg of the fourth pair"), std::string::npos) << d[1].text;
}

TEST(DescriberTest, LongChainIsALimblessBody) {
  RigBuilder b;
  int j = b.Add("Bone", -1, {0, 0.1, 0});
  for (int i = 1; i < 300; ++i) j = b.Add("Bone." + std::to_string(i), j, {0, 0.1, 0.05 * i});
  const auto t0 = std::chrono::steady_clock::now();
  const auto d = b.Describe();
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(d.size(), 300u);
  EXPECT_EQ(d.back().part, BodyPart::kHead);
  for (size_t i = 1; i + 1 < d.size(); ++i) {
    EXPECT_EQ(d[i].part, BodyPart::kSpine) << i;
    EXPECT_EQ(d[i].side, JointSide::kCenter);
  }
  EXPECT_NE(d[10].text.find("bends in waves"), std::string::npos) << d[10].text;
  EXPECT_EQ(d[1].level, ChainLevel::kBase);
  EXPECT_EQ(d[150].level, ChainLevel::kMiddle);
  EXPECT_EQ(d[297].level, ChainLevel::kDistal);
  EXPECT_LT(ms, 200.0);  // quadratic parts stay small even at 300 joints
}

TEST(DescriberTest, NameStylesGiveTheSideWhereGeometryIsSilent) {
  // Every joint on the center line: only the names can say the side.
  const std::vector<std::pair<std::string, JointSide>> names = {
      {"lhumerus", JointSide::kLeft},
      {"rfemur", JointSide::kRight},
      {"LeftUpLeg", JointSide::kLeft},
      {"mixamorig:RightArm", JointSide::kRight},
      {"CC_Base_L_Upperarm", JointSide::kLeft},
      {"UpperArm_R", JointSide::kRight},
      {"Ear1_L", JointSide::kLeft},
      {"hand.R", JointSide::kRight},
      {"thigh_l", JointSide::kLeft},
      {"lShldr", JointSide::kLeft},
      {"RHipJoint", JointSide::kRight},
      {"LowerBack", JointSide::kCenter},
      {"lowerneck", JointSide::kCenter},
      {"LowerArm_L", JointSide::kLeft},
      {"Root", JointSide::kCenter},
      {"rhand", JointSide::kRight},
  };
  RigBuilder b;
  b.Add("Hips", -1, {0, 1, 0});
  for (size_t i = 0; i < names.size(); ++i) b.Add(names[i].first, 0, {0, 1.0, 0.01 * i});
  const auto d = b.Describe();
  for (size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(d[i + 1].side, names[i].second) << names[i].first << ": " << d[i + 1].text;
  }
}

TEST(DescriberTest, NamesOutvoteARestPoseThatIsMirrored) {
  // A rig whose rest pose puts the "_L" limbs at -x (a wrong or mirrored export).
  RigBuilder b;
  const int hips = b.Add("Hips", -1, {0, 1, 0});
  int j = b.Add("UpperLeg_L", hips, {-0.1, 0.95, 0});
  j = b.Add("LowerLeg_L", j, {-0.1, 0.5, 0});
  b.Add("Foot_L", j, {-0.1, 0.05, 0});
  j = b.Add("UpperLeg_R", hips, {0.1, 0.95, 0});
  j = b.Add("LowerLeg_R", j, {0.1, 0.5, 0});
  b.Add("Foot_R", j, {0.1, 0.05, 0});
  const auto d = b.Describe();
  for (int k = 1; k <= 6; ++k) {
    EXPECT_EQ(d[k].side, k <= 3 ? JointSide::kLeft : JointSide::kRight) << d[k].text;
    EXPECT_FALSE(d[k].name_conflicts_with_side);
  }
}

TEST(DescriberTest, AMislabelledJointInsideALimbFollowsItsLimbAndIsFlagged) {
  RigBuilder b;
  const int chest = b.Add("Chest", -1, {0, 1.5, 0});
  b.Add("Head", chest, {0, 1.7, 0});
  for (double s : {1.0, -1.0}) {
    const std::string side = s > 0 ? "_L" : "_R", other = s > 0 ? "_R" : "_L";
    int j = b.Add("Shoulder" + side, chest, {0.05 * s, 1.5, 0});
    j = b.Add("UpperArm" + side, j, {0.2 * s, 1.5, 0});
    j = b.Add("LowerArm" + side, j, {0.45 * s, 1.5, 0});
    b.Add("Hand" + side, j, {0.7 * s, 1.5, 0});
    b.Add("Thumb" + other, j, {0.68 * s, 1.52, 0.05});  // the Quaternius knight's naming
  }
  const auto d = b.Describe();
  const int thumb_on_left = b.skeleton.Find("Thumb_R");
  EXPECT_EQ(d[thumb_on_left].side, JointSide::kLeft) << d[thumb_on_left].text;
  EXPECT_TRUE(d[thumb_on_left].name_conflicts_with_side);
  EXPECT_EQ(d[b.skeleton.Find("Hand_L")].side, JointSide::kLeft);
  EXPECT_FALSE(d[b.skeleton.Find("Hand_L")].name_conflicts_with_side);
  EXPECT_EQ(d[b.skeleton.Find("Thumb_L")].side, JointSide::kRight);
}

// A named hand: Hand_L with thumb, index and little finger chains.
RigBuilder NamedArm() {
  RigBuilder b;
  const int chest = b.Add("Chest", -1, {0, 1.4, 0});
  b.Add("Head", chest, {0, 1.7, 0});
  int j = b.Add("UpperArm_L", chest, {0.2, 1.5, 0});
  j = b.Add("LowerArm_L", j, {0.45, 1.5, 0});
  const int hand = b.Add("Hand_L", j, {0.7, 1.5, 0});
  j = b.Add("Thumb1_L", hand, {0.72, 1.5, 0.04});
  j = b.Add("Thumb2_L", j, {0.75, 1.5, 0.06});
  b.Add("Thumb3_L", j, {0.78, 1.5, 0.07});
  j = b.Add("Index1_L", hand, {0.8, 1.5, 0.02});
  b.Add("Index2_L", j, {0.84, 1.5, 0.02});
  b.Add("Pinky1_L", hand, {0.78, 1.5, -0.03});
  return b;
}

TEST(DescriberTest, DigitsAreNumberedWithTheirLevel) {
  const RigBuilder b = NamedArm();
  const auto d = b.Describe();
  auto of = [&](const char* name) { return d[b.skeleton.Find(name)]; };
  EXPECT_EQ(of("Hand_L").level, ChainLevel::kDistal);
  EXPECT_EQ(of("Hand_L").segment, LimbSegment::kMain);
  EXPECT_EQ(of("Thumb1_L").digit, 1);
  EXPECT_EQ(of("Thumb1_L").level, ChainLevel::kBase);
  EXPECT_EQ(of("Thumb2_L").level, ChainLevel::kMiddle);
  EXPECT_EQ(of("Thumb3_L").text,
            "tip of the first digit of the left front limb (arm), it opposes the other digits to "
            "grip");
  EXPECT_EQ(of("Index2_L").digit, 2);
  EXPECT_EQ(of("Index2_L").level, ChainLevel::kTip);
  EXPECT_EQ(of("Pinky1_L").digit, 5);
  EXPECT_EQ(of("Pinky1_L").segment, LimbSegment::kDigit);
}

TEST(DescriberTest, BonesPlantedOnTheGroundOffTheRootAreGroundTargets) {
  // Quaternius style: the root sits on the ground, the body above it, IK feet hang off the root.
  RigBuilder b;
  const int root = b.Add("root", -1, {0, 0, 0});
  const int body = b.Add("Body", root, {0, 1.0, 0});
  b.Add("Head", body, {0, 1.3, 0.3});
  for (const char* side : {"_L", "_R"}) {
    const double s = side[1] == 'L' ? 1 : -1;
    int j = b.Add(std::string("UpperLeg") + side, body, {0.2 * s, 0.9, 0});
    b.Add(std::string("LowerLeg") + side, j, {0.2 * s, 0.45, 0});
  }
  b.Add("Foot_L", root, {0.2, 0.02, 0});
  b.Add("Bone", root, {-0.2, 0.0, 0});  // unnamed, on the ground, off the root
  const auto d = b.Describe();
  const auto& foot = d[b.skeleton.Find("Foot_L")];
  EXPECT_EQ(foot.segment, LimbSegment::kGroundTarget) << foot.text;
  EXPECT_EQ(foot.part, BodyPart::kHindLeg) << foot.text;
  EXPECT_EQ(foot.text,
            "ground contact target of the left hind limb (leg), it marks where the limb's end "
            "meets the ground");
  const auto& bone = d[b.skeleton.Find("Bone")];
  EXPECT_EQ(bone.segment, LimbSegment::kGroundTarget) << bone.text;
  EXPECT_EQ(bone.side, JointSide::kRight) << bone.text;
  // The legs end in the air in the rest pose; their targets make them legs that reach the ground.
  EXPECT_EQ(d[b.skeleton.Find("LowerLeg_L")].level, ChainLevel::kDistal);
  EXPECT_NE(d[b.skeleton.Find("LowerLeg_L")].text.find("touches the ground"), std::string::npos);
}

TEST(DescriberTest, NamedPartsOfHeadsWingsFinsAndTails) {
  RigBuilder b;
  const int root = b.Add("Root", -1, {0, 1, 0});
  const int thorax = b.Add("Thorax", root, {0, 1, 0.2});
  const int head = b.Add("Head", thorax, {0, 1.1, 0.4});
  b.Add("Jaw", head, {0, 1.05, 0.45});
  b.Add("Tongue1", head, {0, 1.06, 0.46});
  b.Add("Eye_L", head, {0.03, 1.12, 0.45});
  int ear = b.Add("Ear1_R", head, {-0.05, 1.15, 0.4});
  b.Add("Ear2_R", ear, {-0.08, 1.2, 0.4});
  int wing = b.Add("Wing_L", thorax, {0.1, 1.1, 0.2});
  b.Add("Wing2_L", wing, {0.6, 1.2, 0.2});
  b.Add("Fin_R", thorax, {-0.1, 0.9, 0.2});
  int tail = b.Add("Tail1", root, {0, 1, -0.3});
  b.Add("Sting", tail, {0, 0.95, -0.6});
  const auto d = b.Describe();
  auto of = [&](const char* name) { return d[b.skeleton.Find(name)]; };
  EXPECT_EQ(of("Jaw").part, BodyPart::kJaw);
  EXPECT_EQ(of("Tongue1").part, BodyPart::kTongue);
  EXPECT_EQ(of("Eye_L").part, BodyPart::kEye);
  EXPECT_EQ(of("Eye_L").text, "left eye, it aims the gaze");
  EXPECT_EQ(of("Ear2_R").text, "tip of the right ear, it turns to catch sounds");
  EXPECT_EQ(of("Wing2_L").part, BodyPart::kWing);
  EXPECT_EQ(of("Wing2_L").side, JointSide::kLeft);
  EXPECT_EQ(of("Fin_R").part, BodyPart::kFin);
  EXPECT_EQ(of("Sting").part, BodyPart::kTail);
  EXPECT_EQ(of("Sting").level, ChainLevel::kTip);
}

TEST(DescriberTest, RandomTreesNeverBreakIt) {
  std::mt19937 rng(1234);  // seeded: the same trees every run
  std::uniform_real_distribution<double> coord(-1.0, 1.0);
  const std::vector<std::string> words = {"Bone",  "Hand_L", "Foot_R",  "Tail",   "Head",  "Spine",
                                          "Ear_L", "Wing_R", "LeftArm", "rThigh", "Fin_L", "Jaw"};
  for (int trial = 0; trial < 200; ++trial) {
    RigBuilder b;
    const int joints = 1 + static_cast<int>(rng() % 60);
    for (int j = 0; j < joints; ++j) {
      const int parent = j == 0 ? -1 : static_cast<int>(rng() % j);
      const Vector3d p = trial % 10 == 0 ? Vector3d::Zero()  // every joint at one point
                                         : Vector3d(coord(rng), coord(rng), coord(rng));
      b.Add(words[rng() % words.size()] + std::to_string(j), parent, p);
    }
    const auto d = b.Describe();
    ASSERT_EQ(static_cast<int>(d.size()), joints);
    for (const auto& x : d) {
      ASSERT_FALSE(x.text.empty());
      EXPECT_EQ(x.text.find("left") != std::string::npos, x.side == JointSide::kLeft) << x.text;
      EXPECT_EQ(x.text.find("right") != std::string::npos, x.side == JointSide::kRight) << x.text;
    }
  }
}

TEST(DescriberTest, IsDeterministic) {
  const RigBuilder b = UnnamedQuadruped();
  const auto a = b.Describe(), c = b.Describe();
  ASSERT_EQ(a.size(), c.size());
  for (size_t j = 0; j < a.size(); ++j) EXPECT_EQ(a[j].text, c[j].text);
}

TEST(DescriberTest, WordsRoundTrip) {
  for (int i = 0; i <= static_cast<int>(BodyPart::kAppendage); ++i) {
    const auto p = static_cast<BodyPart>(i);
    EXPECT_EQ(ParseBodyPart(BodyPartName(p)), p) << BodyPartName(p);
  }
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(ParseChainLevel(ChainLevelName(static_cast<ChainLevel>(i))),
              static_cast<ChainLevel>(i));
  }
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(ParseLimbSegment(LimbSegmentName(static_cast<LimbSegment>(i))),
              static_cast<LimbSegment>(i));
  }
  EXPECT_EQ(ParseJointSide("left"), JointSide::kLeft);
  EXPECT_FALSE(ParseJointSide("Left").has_value());
  EXPECT_FALSE(ParseBodyPart("paw").has_value());
}

TEST(DescriberTest, OverridesReplaceTextAndRecomposeFromFields) {
  const RigBuilder b = UnnamedBiped();
  auto d = b.Describe();
  const std::string yaml =
      "format: anyrig-joint-descriptions/1\n"
      "rig: test\n"
      "joints:\n"
      "  Bone.004: \"the head, it looks at things\"\n"
      "  Bone.001: {part: tail, level: tip, role: \"it wags\"}\n";
  auto o = ReadDescriptionOverridesString(yaml, "rig.yaml");
  ASSERT_TRUE(o.ok()) << o.status().message();
  ASSERT_TRUE(ApplyDescriptionOverrides(*o, b.skeleton, &d).ok());
  EXPECT_EQ(d[4].text, "the head, it looks at things");
  EXPECT_EQ(d[1].part, BodyPart::kTail);
  EXPECT_EQ(d[1].text, "tip of the tail, on the body's center line, it wags");
}

TEST(DescriberTest, OverrideErrorsNameFileAndKey) {
  auto expect_error = [](const std::string& yaml, const std::vector<std::string>& parts) {
    auto o = ReadDescriptionOverridesString(yaml, "my_rig.yaml");
    ASSERT_FALSE(o.ok()) << yaml;
    for (const std::string& p : parts) {
      EXPECT_NE(o.status().message().find(p), std::string::npos) << o.status().message();
    }
  };
  expect_error("joints: {}\ncolour: red\n", {"my_rig.yaml:2", "unknown key 'colour'"});
  expect_error("joints:\n  Hand_L: {sidee: left}\n", {"my_rig.yaml:2", "joints.Hand_L.sidee"});
  expect_error("joints:\n  Hand_L: {side: up}\n", {"joints.Hand_L.side", "'up'"});
  expect_error("joints:\n  Hand_L: {pair: two}\n", {"joints.Hand_L.pair"});
  expect_error("joints:\n  Hand_L: [a, b]\n", {"joints.Hand_L"});
  expect_error("joints: [1, 2]\n", {"joints"});
  expect_error("format: something-else\n", {"format"});
  expect_error("joints:\n  Hand_L: {side: left\n", {"my_rig.yaml:"});  // malformed
  expect_error("joints:\n  A: x\n  A: y\n", {"joints.A"});

  const RigBuilder b = UnnamedBiped();
  auto d = b.Describe();
  const auto before = d;
  auto o = ReadDescriptionOverridesString("joints:\n  Bone.004: hi\n  NoSuchJoint: x\n", "r.yaml");
  ASSERT_TRUE(o.ok());
  const Status s = ApplyDescriptionOverrides(*o, b.skeleton, &d);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("r.yaml"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("NoSuchJoint"), std::string::npos) << s.message();
  EXPECT_EQ(d[4].text, before[4].text);  // nothing applied

  auto missing = ReadDescriptionOverridesFile("/nonexistent/dir/x.yaml");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("/nonexistent/dir/x.yaml"), std::string::npos);
}

TEST(DescriberTest, WrittenYamlReadsBackToTheSameDescriptions) {
  for (const RigBuilder& rig : {NamedArm(), UnnamedBiped()}) {
    const auto d = rig.Describe();
    auto o = ReadDescriptionOverridesString(WriteDescriptionsYaml(rig.skeleton, d), "w.yaml");
    ASSERT_TRUE(o.ok()) << o.status().message();
    std::vector<JointDescription> blank(d.size());
    ASSERT_TRUE(ApplyDescriptionOverrides(*o, rig.skeleton, &blank).ok());
    for (size_t j = 0; j < d.size(); ++j) {
      EXPECT_EQ(blank[j].text, d[j].text);
      EXPECT_EQ(blank[j].digit, d[j].digit) << d[j].text;
    }
  }
  const RigBuilder b = UnnamedQuadruped();
  const auto d = b.Describe();
  const std::string yaml = WriteDescriptionsYaml(b.skeleton, d, "quadruped");
  auto o = ReadDescriptionOverridesString(yaml, "written.yaml");
  ASSERT_TRUE(o.ok()) << o.status().message() << "\n" << yaml;
  EXPECT_EQ(o->joints.size(), d.size());
  // Apply onto blank descriptions: every field and text comes from the file.
  std::vector<JointDescription> blank(d.size());
  ASSERT_TRUE(ApplyDescriptionOverrides(*o, b.skeleton, &blank).ok());
  for (size_t j = 0; j < d.size(); ++j) {
    EXPECT_EQ(blank[j].text, d[j].text);
    EXPECT_EQ(blank[j].side, d[j].side);
    EXPECT_EQ(blank[j].part, d[j].part);
    EXPECT_EQ(blank[j].level, d[j].level);
    EXPECT_EQ(blank[j].segment, d[j].segment);
    EXPECT_EQ(blank[j].role, d[j].role);
    EXPECT_EQ(blank[j].pair, d[j].pair);
    EXPECT_EQ(ComposeDescriptionText(blank[j]), d[j].text);
  }

  char dir[] = "/tmp/describer_test_XXXXXX";
  ASSERT_NE(mkdtemp(dir), nullptr);
  const std::string path = std::string(dir) + "/joints.yaml";
  ASSERT_TRUE(WriteDescriptionsYamlFile(path, b.skeleton, d, "quadruped").ok());
  auto from_file = ReadDescriptionOverridesFile(path);
  ASSERT_TRUE(from_file.ok()) << from_file.status().message();
  EXPECT_EQ(from_file->joints.size(), d.size());
  EXPECT_FALSE(
      WriteDescriptionsYamlFile(std::string(dir) + "/no/such/dir/j.yaml", b.skeleton, d).ok());
  std::remove(path.c_str());
  rmdir(dir);
}

// ---------------------------------------------------------------------------------------------
// Real data: one clip per manifest skeleton (and per naming variant), in canonical form with
// the rig profiles of configs/rigs (reference pose, axes) as the pipeline makes it.
// ---------------------------------------------------------------------------------------------

struct DescribedRig {
  std::string name, file;
  Skeleton skeleton;
  std::vector<Vector3d> positions;
  std::vector<JointDescription> descriptions;
  int Find(const std::string& joint) const { return skeleton.Find(joint); }
  const JointDescription& Of(const std::string& joint) const {
    const int j = skeleton.Find(joint);
    EXPECT_GE(j, 0) << name << " lacks " << joint;
    return descriptions.at(j < 0 ? 0 : j);
  }
};

std::vector<ManifestEntry> SharedManifest() {
  auto manifest = ReadManifest(std::string(ANYRIG_SHARED_DIR) + "/data/manifest.jsonl");
  return manifest.ok() ? *manifest : std::vector<ManifestEntry>();
}

const std::vector<DescribedRig>& RealRigs() {
  static const std::vector<DescribedRig> rigs = [] {
    std::vector<DescribedRig> out;
    const std::string data = std::string(ANYRIG_SHARED_DIR) + "/data/";
    std::set<std::string> seen;
    const auto profiles = LoadRigProfiles(std::string(ANYRIG_SOURCE_DIR) + "/configs/rigs");
    EXPECT_TRUE(profiles.ok()) << profiles.status().message();
    for (const ManifestEntry& entry : SharedManifest()) {
      std::string name = entry.skeleton;
      const std::string& file = entry.file;
      // The CMU trials 131_* use other joint names than 02_01 and 05_06.
      if (name == "cmu" && file.find("131_") != std::string::npos) name = "cmu-131";
      if (name.empty() || !seen.insert(name).second) continue;
      auto bvh = ReadBvhFile(data + file);
      if (!bvh.ok()) {
        ADD_FAILURE() << bvh.status().message();
        continue;
      }
      // The rig's profile from configs/rigs (the pipeline's own), else the default one.
      const RigProfile* known = profiles.ok() ? FindRigProfile(*profiles, bvh->skeleton) : nullptr;
      const RigProfile profile = known ? *known : DefaultRigProfile();
      auto rig = MakeCanonicalRig(bvh->skeleton, bvh->motion, profile);
      if (!rig.ok()) {
        ADD_FAILURE() << file << ": " << rig.status().message();
        continue;
      }
      const WorldMotion w = RestPoseWorld(rig->skeleton);
      DescribedRig r;
      r.name = name;
      r.file = file;
      r.skeleton = rig->skeleton;
      r.positions.assign(w.positions.begin(), w.positions.begin() + w.num_joints);
      std::vector<Vector3d> ends(w.end_sites.begin(), w.end_sites.begin() + w.num_end_sites);
      auto d = DescribeJoints(r.skeleton, r.positions, ends);
      if (!d.ok()) {
        ADD_FAILURE() << file << ": " << d.status().message();
        continue;
      }
      r.descriptions = *d;
      out.push_back(std::move(r));
    }
    return out;
  }();
  return rigs;
}

const DescribedRig* Rig(const std::string& name) {
  for (const auto& r : RealRigs()) {
    if (r.name == name) return &r;
  }
  return nullptr;
}

#define REQUIRE_REAL_DATA()                                                                 \
  if (access((std::string(ANYRIG_SHARED_DIR) + "/data/manifest.jsonl").c_str(), R_OK) != 0) \
  GTEST_SKIP() << "no real data under " << ANYRIG_SHARED_DIR

// Joints whose names state the wrong side in the source files, and the side they really are on.
const std::map<std::pair<std::string, std::string>, JointSide> kMislabelled = {
    {{"KnightCharacter", "Thumb_R"}, JointSide::kLeft},  // child of LowerArm_L, at +x
    {{"KnightCharacter", "Thumb2_R"}, JointSide::kLeft},
    {{"KnightCharacter", "Thumb_L"}, JointSide::kRight},  // child of LowerArm_R, at -x
    {{"KnightCharacter", "Thumb2_L"}, JointSide::kRight},
    {{"Frog", "FrontLeg_L_001"}, JointSide::kRight},  // girdle of FrontUpLeg_R, at -x
};

TEST(DescriberRealDataTest, NamedSidesAreNeverSwapped) {
  REQUIRE_REAL_DATA();
  ASSERT_GE(RealRigs().size(), 39u);
  int checked = 0;
  for (const auto& r : RealRigs()) {
    // Pairs found by the canonical-form code, independently of the describer's name parser.
    for (const auto& [left, right] : FindSidePairs(r.skeleton)) {
      for (auto [joint, side] : {std::pair{left, JointSide::kLeft}, {right, JointSide::kRight}}) {
        const auto it = kMislabelled.find({r.name, r.skeleton.names[joint]});
        const JointSide expected = it == kMislabelled.end() ? side : it->second;
        EXPECT_EQ(r.descriptions[joint].side, expected)
            << r.name << " " << r.skeleton.names[joint] << ": " << r.descriptions[joint].text;
        ++checked;
      }
    }
    for (int j = 0; j < r.skeleton.num_joints(); ++j) {
      const auto& d = r.descriptions[j];
      const std::string& text = d.text;
      const bool says_left = text.find("left") != std::string::npos;
      const bool says_right = text.find("right") != std::string::npos;
      EXPECT_EQ(says_left, d.side == JointSide::kLeft)
          << r.name << " " << r.skeleton.names[j] << ": " << text;
      EXPECT_EQ(says_right, d.side == JointSide::kRight)
          << r.name << " " << r.skeleton.names[j] << ": " << text;
      // Every name/side conflict is a known mislabel, and the geometry agrees with the side.
      const auto it = kMislabelled.find({r.name, r.skeleton.names[j]});
      EXPECT_EQ(d.name_conflicts_with_side, it != kMislabelled.end())
          << r.name << " " << r.skeleton.names[j];
      if (d.side != JointSide::kCenter && d.name_conflicts_with_side) {
        EXPECT_EQ(r.positions[j].x() > r.positions[0].x(), d.side == JointSide::kLeft)
            << r.skeleton.names[j];
      }
    }
  }
  EXPECT_GT(checked, 700);  // 738 sided joints in pairs on the data of 2026-12
}

TEST(DescriberRealDataTest, LeftAndRightReadAlikeButForTheSide) {
  REQUIRE_REAL_DATA();
  for (const auto& r : RealRigs()) {
    std::map<std::string, int> balance;  // text with the side word blanked: +1 left, -1 right
    for (const auto& d : r.descriptions) {
      std::string t = d.text;
      for (const char* side : {"left", "right"}) {
        const size_t at = t.find(side);
        if (at != std::string::npos) t.replace(at, std::string(side).size(), "SIDE");
      }
      if (d.side == JointSide::kLeft) ++balance[t];
      if (d.side == JointSide::kRight) --balance[t];
    }
    for (const auto& [text, count] : balance) {
      EXPECT_EQ(count, 0) << r.name << ": \"" << text << "\" is not mirrored";
    }
  }
}

TEST(DescriberRealDataTest, FoxFrontPawReadsLikeHumanHand) {
  REQUIRE_REAL_DATA();
  const struct {
    std::string rig, left, right;
  } distal_front[] = {
      {"Fox", "FrontLowerLeg_L", "FrontLowerLeg_R"},
      {"Wolf", "FrontLowerLeg_L", "FrontLowerLeg_R"},
      {"bandai", "Hand_L", "Hand_R"},
      {"accad", "LeftHand", "RightHand"},
      {"cmu", "LeftHand", "RightHand"},
      {"cmu-131", "LeftWrist", "RightWrist"},
      {"cmu-cc3", "CC_Base_L_Hand", "CC_Base_R_Hand"},
      {"cmu-daz", "lHand", "rHand"},
      {"KnightCharacter", "Palm_L", "Palm_R"},
      {"Trex", "FrontFoot_L", "FrontFoot_R"},
  };
  for (const auto& c : distal_front) {
    const DescribedRig* r = Rig(c.rig);
    ASSERT_NE(r, nullptr) << c.rig;
    for (const auto& [joint, side] :
         {std::pair{c.left, std::string("left")}, {c.right, std::string("right")}}) {
      const JointDescription& d = r->Of(joint);
      EXPECT_NE(d.text.find("distal segment of the " + side + " front limb"), std::string::npos)
          << c.rig << " " << joint << ": " << d.text;
      EXPECT_TRUE(d.part == BodyPart::kArm || d.part == BodyPart::kFrontLeg) << d.text;
    }
  }
  // The paw carries the body, the hand grasps: same words for side, limb and level.
  EXPECT_EQ(Rig("Fox")->Of("FrontLowerLeg_L").part, BodyPart::kFrontLeg);
  EXPECT_EQ(Rig("bandai")->Of("Hand_L").part, BodyPart::kArm);
  const struct {
    std::string rig, joint;
  } distal_hind[] = {{"Fox", "BackLowerLeg_L"},
                     {"bandai", "Foot_L"},
                     {"cmu", "LeftFoot"},
                     {"Trex", "BackLowLeg_L"}};
  for (const auto& c : distal_hind) {
    const JointDescription& d = Rig(c.rig)->Of(c.joint);
    EXPECT_NE(d.text.find("distal segment of the left hind limb"), std::string::npos)
        << c.rig << ": " << d.text;
  }
}

TEST(DescriberRealDataTest, SpiderLegsAreNumberedPairsFrontToBack) {
  REQUIRE_REAL_DATA();
  const DescribedRig* spider = Rig("Spider");
  ASSERT_NE(spider, nullptr);
  const std::map<std::string, int> pair_of = {
      {"FrontLeg", 1}, {"MidFrontLeg", 2}, {"MidBackLeg", 3}, {"BackLeg", 4}};
  const char* ordinals[] = {"", "first", "second", "third", "fourth"};
  for (const auto& [stem, pair] : pair_of) {
    for (const char* suffix : {"_L", "2_L", "3_L", "_R", "2_R", "3_R"}) {
      const JointDescription& d = spider->Of(stem + suffix);
      EXPECT_EQ(d.part, BodyPart::kLegPair) << stem << suffix << ": " << d.text;
      EXPECT_EQ(d.pair, pair) << stem << suffix << ": " << d.text;
      EXPECT_NE(d.text.find(std::string("leg of the ") + ordinals[pair] + " pair"),
                std::string::npos)
          << d.text;
    }
  }
  // The wasp's three pairs (Top, Mid, Bottom) are numbered too.
  const DescribedRig* wasp = Rig("Wasp");
  ASSERT_NE(wasp, nullptr);
  EXPECT_EQ(wasp->Of("TopLeg1_L").pair, 1);
  EXPECT_EQ(wasp->Of("MidLeg1_R").pair, 2);
  EXPECT_EQ(wasp->Of("BottomLeg3_L").pair, 3);
  EXPECT_EQ(wasp->Of("Wing_L").part, BodyPart::kWing);
}

TEST(DescriberRealDataTest, TailsAreTailsAndHeadsAreHeads) {
  REQUIRE_REAL_DATA();
  int tails = 0;
  for (const auto& r : RealRigs()) {
    for (int j = 0; j < r.skeleton.num_joints(); ++j) {
      const std::string& name = r.skeleton.names[j];
      const auto& d = r.descriptions[j];
      if (name.rfind("Tail", 0) == 0) {
        EXPECT_EQ(d.part, BodyPart::kTail) << r.name << " " << name << ": " << d.text;
        EXPECT_EQ(d.side, JointSide::kCenter) << r.name << " " << name << ": " << d.text;
        EXPECT_NE(d.text.find("tail"), std::string::npos) << d.text;
        ++tails;
      }
      if (name == "Head" || name == "head" || name == "CC_Base_Head") {
        EXPECT_EQ(d.part, BodyPart::kHead) << r.name << ": " << d.text;
      }
    }
  }
  EXPECT_GT(tails, 100);
  const DescribedRig* fox = Rig("Fox");
  EXPECT_EQ(fox->Of("Tail1").level, ChainLevel::kBase);
  EXPECT_EQ(fox->Of("Tail8").level, ChainLevel::kTip);
  const DescribedRig* snake = Rig("Snake");
  ASSERT_NE(snake, nullptr);
  EXPECT_EQ(snake->Of("LowerMouth").part, BodyPart::kJaw);
  EXPECT_EQ(snake->Of("Tongue2").part, BodyPart::kTongue);
  EXPECT_NE(snake->Of("Body").text.find("bends in waves"), std::string::npos)
      << snake->Of("Body").text;
}

TEST(DescriberRealDataTest, TextsNameFunctionsNotSpecies) {
  REQUIRE_REAL_DATA();
  std::set<std::string> species;
  for (const ManifestEntry& entry : SharedManifest()) {
    for (const std::string* field : {&entry.species, &entry.family}) {
      std::stringstream words(*field);
      std::string w;
      while (words >> w) species.insert(w);
    }
  }
  species.erase("white");  // "white horse": the colour is no species
  // Quaternius' "Skeleton" enemy: every root is "the root of the skeleton", a function word.
  species.erase("skeleton");
  species.erase("other");
  ASSERT_GT(species.size(), 20u);
  for (const auto& r : RealRigs()) {
    for (const auto& d : r.descriptions) {
      ASSERT_FALSE(d.text.empty());
      for (const std::string& s : species) {
        // Whole words only ("ear" is no species, but "rat" hides in "separate").
        std::stringstream words(d.text);
        std::string w;
        while (words >> w) {
          w.erase(std::remove_if(w.begin(), w.end(),
                                 [](char c) { return c == ',' || c == '(' || c == ')'; }),
                  w.end());
          EXPECT_NE(w, s) << r.name << ": " << d.text;
        }
      }
    }
  }
}

TEST(DescriberRealDataTest, ExampleOverrideFileAppliesToItsRig) {
  REQUIRE_REAL_DATA();
  const std::string path =
      std::string(ANYRIG_SOURCE_DIR) + "/configs/describer/knight_example.yaml";
  auto o = ReadDescriptionOverridesFile(path);
  ASSERT_TRUE(o.ok()) << o.status().message();
  const DescribedRig* knight = Rig("KnightCharacter");
  ASSERT_NE(knight, nullptr);
  auto d = knight->descriptions;
  ASSERT_TRUE(ApplyDescriptionOverrides(*o, knight->skeleton, &d).ok());
  const int thumb = knight->Find("Thumb_R");
  EXPECT_EQ(d[thumb].text,
            "tip of the first digit of the left front limb (arm), it opposes the fingers to grip");
  EXPECT_NE(d[knight->Find("Head")].text.find("helmet"), std::string::npos);
}

TEST(DescriberRealDataTest, DescribesEveryRigInMicroseconds) {
  REQUIRE_REAL_DATA();
  ASSERT_FALSE(RealRigs().empty());  // read the files before the clock starts
  const auto t0 = std::chrono::steady_clock::now();
  int joints = 0;
  for (const auto& r : RealRigs()) {
    auto d = DescribeJoints(r.skeleton, r.positions);
    ASSERT_TRUE(d.ok());
    joints += static_cast<int>(d->size());
  }
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  const double per_rig = us / RealRigs().size();
  std::printf("described %zu rigs (%d joints) in %.0f us, %.0f us per rig\n", RealRigs().size(),
              joints, us, per_rig);
  EXPECT_LT(per_rig, 5000.0);

  // With ANYRIG_DESCRIPTIONS_MD=path, write every rig's descriptions there for reading by eye
  // (this is how results/joint_descriptions.md is made).
  if (const char* path = std::getenv("ANYRIG_DESCRIPTIONS_MD")) {
    std::ofstream out(path);
    out << "# Joint descriptions of every rig in the data\n\n"
        << "Made by the joint describer (skeleton/describer.h) from the joint names and the\n"
        << "canonical reference pose (rig profiles of configs/rigs) of the first clip of each\n"
        << "manifest `skeleton`; CMU 131_* is listed apart (other joint names). Regenerate:\n"
        << "`ANYRIG_DESCRIPTIONS_MD=$PWD/results/joint_descriptions.md build/tests/skeleton_tests\n"
        << "--gtest_filter=DescriberRealDataTest.DescribesEveryRigInMicroseconds`.\n"
        << "(name says otherwise): the joint's name states a side that its limb contradicts.\n";
    for (const auto& r : RealRigs()) {
      out << "\n## " << r.name << " (" << r.file << ", " << r.skeleton.num_joints()
          << " joints)\n\n";
      for (int j = 0; j < r.skeleton.num_joints(); ++j) {
        out << "- `" << r.skeleton.names[j] << "`: " << r.descriptions[j].text
            << (r.descriptions[j].name_conflicts_with_side ? " (name says otherwise)" : "") << "\n";
      }
    }
  }
}

}  // namespace
}  // namespace anyrig
