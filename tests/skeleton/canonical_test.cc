#include "skeleton/canonical.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>

#include "skeleton/bvh.h"
#include "skeleton/feature_path.h"
#include "skeleton/kinematics.h"
#include "skeleton/manifest.h"
#include "skeleton/rotation.h"

namespace anyrig {
namespace {

const std::vector<Channel> kSix = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                                   Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
const std::vector<Channel> kThree = {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};

// A T-posed human, Y up, facing +Z (left = +X): feet tips at y = 0, head tip at y = 170.
Skeleton Human() {
  Skeleton s;
  auto add = [&](const std::string& name, int parent, Eigen::Vector3d offset) {
    s.names.push_back(name);
    s.parents.push_back(parent);
    s.offsets.push_back(offset);
    s.channels.push_back(parent < 0 ? kSix : kThree);
    return s.num_joints() - 1;
  };
  const int hips = add("Hips", -1, {0, 95, 0});
  const int spine = add("Spine", hips, {0, 20, 0});
  const int head = add("Head", spine, {0, 40, 0});
  s.end_sites.push_back({head, {0, 15, 0}});
  for (const auto& [side, x] : {std::pair<std::string, double>{"Left", 1.0}, {"Right", -1.0}}) {
    const int up_leg = add(side + "UpLeg", hips, {x * 10, 0, 0});
    const int leg = add(side + "Leg", up_leg, {0, -45, 0});
    const int foot = add(side + "Foot", leg, {0, -45, 0});
    s.end_sites.push_back({foot, {0, -5, 12}});
    const int arm = add(side + "Arm", spine, {x * 18, 30, 0});
    const int hand = add(side + "Hand", arm, {x * 55, 0, 0});
    s.end_sites.push_back({hand, {x * 10, 0, 0}});
  }
  EXPECT_TRUE(s.Validate().ok());
  return s;
}

// The same rig with every offset turned by `r` (a rig authored in other axes).
Skeleton Turned(const Skeleton& s, const Eigen::Quaterniond& r) {
  Skeleton out = s;
  for (auto& o : out.offsets) o = r * o;
  for (auto& e : out.end_sites) e.offset = r * e.offset;
  return out;
}

Motion Wiggle(const Skeleton& s, int frames, unsigned seed, const Eigen::Vector3d& drift) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> angle(-20, 20);
  Motion m = Motion::RestPose(s, frames, 30.0);
  for (int t = 0; t < frames; ++t) {
    for (int j = 0; j < s.num_joints(); ++j) {
      m.rotation(t, j) = EulerToQuaternion({angle(rng), angle(rng), angle(rng)}, {2, 0, 1});
    }
    m.translation(t, 0) = s.offsets[0] + drift * t;
  }
  return m;
}

// Largest world distance over joints >= first_joint and every End Site. Folded ancestors
// (joints below the motion root) that move come back at their frame-0 place by design.
double MaxWorldError(const Skeleton& s, const Motion& a, const Motion& b, int first_joint = 0) {
  const WorldMotion wa = ForwardKinematics(s, a), wb = ForwardKinematics(s, b);
  double worst = 0;
  for (int t = 0; t < wa.num_frames; ++t) {
    for (int j = first_joint; j < wa.num_joints; ++j) {
      worst = std::max(worst, (wa.position(t, j) - wb.position(t, j)).norm());
    }
  }
  for (size_t i = 0; i < wa.end_sites.size(); ++i) {
    worst = std::max(worst, (wa.end_sites[i] - wb.end_sites[i]).norm());
  }
  return worst;
}

// Canonical world position of joint `name` in the canonical rest pose.
Eigen::Vector3d CanonicalRestPosition(const CanonicalRig& rig, const std::string& name) {
  return RestPoseWorld(rig.skeleton).positions[rig.skeleton.Find(name)];
}

TEST(CanonicalTest, HeightOfAKnownRigIsItsVerticalExtentWithEndSites) {
  const Skeleton s = Human();
  auto rig = MakeCanonicalRig(s, Motion(), DefaultRigProfile());
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  EXPECT_NEAR(rig->height, 170.0, 1e-9);
  EXPECT_EQ(rig->reference_source, "rest");
  // Canonical rest pose: lowest point on y = 0, highest at y = 1.
  const WorldMotion rest = RestPoseWorld(rig->skeleton);
  double lo = 1e9, hi = -1e9;
  for (const auto& p : rest.end_sites) {
    lo = std::min(lo, p.y());
    hi = std::max(hi, p.y());
  }
  EXPECT_NEAR(lo, 0.0, 1e-12);
  EXPECT_NEAR(hi, 1.0, 1e-12);
}

TEST(CanonicalTest, RigFacingMinusXIsTurnedToPlusZWithLeftOnPlusX) {
  // Yaw -90 degrees takes +Z (the face) to -X.
  const Skeleton s = Turned(Human(), AxisRotation(1, -90));
  auto rig = MakeCanonicalRig(s, Motion(), DefaultRigProfile());
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  EXPECT_LT((rig->forward - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-9);
  EXPECT_LT((rig->up - Eigen::Vector3d::UnitY()).norm(), 1e-9);
  EXPECT_EQ(rig->forward_source, "sides");
  EXPECT_GT(CanonicalRestPosition(*rig, "LeftHand").x(), 0.3);
  EXPECT_LT(CanonicalRestPosition(*rig, "RightHand").x(), -0.3);
  // The toes point forward: +Z.
  const WorldMotion rest = RestPoseWorld(rig->skeleton);
  const int foot = rig->skeleton.Find("LeftFoot");
  for (int e = 0; e < rest.num_end_sites; ++e) {
    if (rig->skeleton.end_sites[e].parent == foot) {
      EXPECT_GT(rest.end_sites[e].z() - rest.positions[foot].z(), 0.05);
    }
  }
}

TEST(CanonicalTest, ZUpRigIsTurnedToYUp) {
  // +90 degrees about X takes +Y to +Z: a Z-up rig facing -Y.
  const Skeleton s = Turned(Human(), AxisRotation(0, 90));
  auto rig = MakeCanonicalRig(s, Motion(), DefaultRigProfile());
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  EXPECT_LT((rig->up - Eigen::Vector3d::UnitZ()).norm(), 1e-9);
  EXPECT_EQ(rig->up_source, "legs");
  EXPECT_LT((rig->forward - Eigen::Vector3d(0, -1, 0)).norm(), 1e-9);
  EXPECT_NEAR(rig->height, 170.0, 1e-9);
  EXPECT_GT(CanonicalRestPosition(*rig, "Head").y(), CanonicalRestPosition(*rig, "Hips").y() + 0.3);
  EXPECT_GT(CanonicalRestPosition(*rig, "LeftHand").x(), 0.3);
}

TEST(CanonicalTest, ProfileOverridesAxes) {
  const Skeleton s = Human();
  RigProfile profile;
  profile.forward = Eigen::Vector3d::UnitX();
  auto rig = MakeCanonicalRig(s, Motion(), profile);
  ASSERT_TRUE(rig.ok());
  EXPECT_EQ(rig->forward_source, "profile");
  EXPECT_LT((rig->forward - Eigen::Vector3d::UnitX()).norm(), 1e-12);
  // A pinned height sets the scale; the measured one stays available.
  profile.height = 200.0;
  auto pinned = MakeCanonicalRig(s, Motion(), profile);
  ASSERT_TRUE(pinned.ok());
  EXPECT_EQ(pinned->height, 200.0);
  EXPECT_NEAR(pinned->measured_height, 170.0, 1e-9);
  EXPECT_NEAR(
      CanonicalRestPosition(*pinned, "Spine").y() - CanonicalRestPosition(*pinned, "Hips").y(),
      20.0 / 200.0, 1e-12);
}

TEST(CanonicalTest, GroundOfAMotionStandingAtMinus100) {
  const Skeleton s = Human();
  Motion m = Motion::RestPose(s, 40, 30.0);
  for (int t = 0; t < m.num_frames; ++t) {
    m.translation(t, 0) = s.offsets[0] + Eigen::Vector3d(0, -100 + (t == 7 ? -30.0 : 0.0), t);
  }
  auto rig = MakeCanonicalRig(s, m, DefaultRigProfile());
  ASSERT_TRUE(rig.ok());
  // One frame dipping 30 below the floor does not move the 5th percentile.
  const double ground = EstimateGroundLevel(*rig, m);
  EXPECT_NEAR(ground, -100.0, 1e-9);
  const Motion canonical = ToCanonical(*rig, m, ground);
  const WorldMotion w = ForwardKinematics(rig->skeleton, canonical);
  double lowest = 1e9;
  for (const auto& p : w.end_sites) lowest = std::min(lowest, p.y());
  EXPECT_NEAR(lowest, -30.0 / 170.0, 1e-9);
  EXPECT_NEAR(w.end_sites[0].y(), 1.0, 1e-9);  // head tip of frame 0: one height up
}

// Bandai-like: a static joint_Root above the Hips that carries the translation.
Skeleton WithStaticRoot(const Skeleton& human) {
  Skeleton s;
  s.names = {"joint_Root"};
  s.parents = {-1};
  s.offsets = {Eigen::Vector3d::Zero()};
  s.channels = {kSix};
  for (int j = 0; j < human.num_joints(); ++j) {
    s.names.push_back(human.names[j]);
    s.parents.push_back(human.parents[j] + 1);
    s.offsets.push_back(human.offsets[j]);
    s.channels.push_back(kSix);
  }
  for (EndSite e : human.end_sites) {
    ++e.parent;
    s.end_sites.push_back(e);
  }
  return s;
}

TEST(CanonicalTest, FindsTheMotionRootBelowStaticAncestors) {
  const Skeleton s = WithStaticRoot(Human());
  Motion m = Wiggle(s, 6, 5, {1, 0, 2});
  for (int t = 0; t < m.num_frames; ++t) {
    m.rotation(t, 0) = AxisRotation(1, 30);  // static, but not identity
    m.translation(t, 0) = {5, 0, -3};
    m.translation(t, 1) = s.offsets[1] + Eigen::Vector3d(t, 0, 0);
  }
  auto root = FindMotionRoot(s, m);
  ASSERT_TRUE(root.ok());
  EXPECT_EQ(*root, 1);
  // A moving ancestor cannot be folded, pinned or not.
  Motion moving = m;
  moving.translation(3, 0).x() += 1;
  EXPECT_EQ(*FindMotionRoot(s, moving), 0);
  // Pinned, a Hips with position channels absorbs it; without them it is an error.
  EXPECT_EQ(*FindMotionRoot(s, moving, "Hips"), 1);
  Skeleton rotation_only = s;
  rotation_only.channels[1] = kThree;
  auto pinned = FindMotionRoot(rotation_only, moving, "Hips");
  ASSERT_FALSE(pinned.ok());
  EXPECT_NE(pinned.status().message().find("joint_Root"), std::string::npos);
  EXPECT_FALSE(FindMotionRoot(s, m, "NoSuchJoint").ok());
  // A root with two children stays the motion root.
  EXPECT_EQ(*FindMotionRoot(Human(), Wiggle(Human(), 4, 1, {0, 0, 0})), 0);
}

TEST(CanonicalTest, RoundTripIsExactAndFoldsTheStaticRoot) {
  const Skeleton s = Turned(WithStaticRoot(Human()), AxisRotation(0, 90));
  Motion m = Wiggle(s, 10, 9, {0, 3, 0});
  for (int t = 0; t < m.num_frames; ++t) {
    m.rotation(t, 0) = AxisRotation(2, 15);
    m.translation(t, 0) = {2, 4, 6};
    m.translation(t, 1) = s.offsets[1] + Eigen::Vector3d(0, 3.0 * t, 0);
  }
  RigProfile profile;
  profile.reference_pose.kind = ReferencePoseKind::kFrame;
  profile.reference_pose.frame = 4;
  auto rig = MakeCanonicalRig(s, m, profile);
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  EXPECT_EQ(rig->motion_root, 1);
  EXPECT_EQ(rig->skeleton.num_joints(), s.num_joints() - 1);
  EXPECT_EQ(rig->skeleton.names[0], "Hips");
  const double ground = EstimateGroundLevel(*rig, m);
  const Motion canonical = ToCanonical(*rig, m, ground);
  // The reference frame is the canonical rest pose.
  for (int j = 0; j < canonical.num_joints; ++j) {
    EXPECT_LT(canonical.rotation(4, j).angularDistance(Eigen::Quaterniond::Identity()), 1e-9) << j;
  }
  const Motion back = FromCanonical(*rig, canonical, ground);
  EXPECT_LT(MaxWorldError(s, m, back) / rig->height, 1e-9);
  for (int t = 0; t < m.num_frames; ++t) {
    EXPECT_LT(back.rotation(t, 0).angularDistance(m.rotation(t, 0)), 1e-12);
    EXPECT_LT((back.translation(t, 0) - m.translation(t, 0)).norm(), 1e-12);
  }
}

TEST(CanonicalTest, FindsSidePairsInEveryNamingStyle) {
  Skeleton s;
  const std::vector<std::string> names = {
      "Root",       "Hand_L",          "Hand_R",          "LeftArm",
      "RightArm",   "CC_Base_L_Thigh", "CC_Base_R_Thigh", "LThumb",
      "RThumb",     "lShldr",          "rShldr",          "lhand",
      "rhand",      "Spine",           "PalmR_L",         "PalmR_R",
      "LowerLeg_L", "LowerLeg_R"};
  for (size_t j = 0; j < names.size(); ++j) {
    s.names.push_back(names[j]);
    s.parents.push_back(j == 0 ? -1 : 0);
    s.offsets.push_back(Eigen::Vector3d::Zero());
    s.channels.push_back(kThree);
  }
  std::set<std::pair<std::string, std::string>> found;
  for (const auto& [l, r] : FindSidePairs(s)) found.insert({s.names[l], s.names[r]});
  const std::set<std::pair<std::string, std::string>> want = {
      {"Hand_L", "Hand_R"},   {"LeftArm", "RightArm"},     {"CC_Base_L_Thigh", "CC_Base_R_Thigh"},
      {"LThumb", "RThumb"},   {"lShldr", "rShldr"},        {"lhand", "rhand"},
      {"PalmR_L", "PalmR_R"}, {"LowerLeg_L", "LowerLeg_R"}};
  EXPECT_EQ(found, want);
}

TEST(CanonicalTest, RestPlausibility) {
  const Skeleton human = Human();
  EXPECT_TRUE(IsPlausibleRestPose(human, Motion()));
  // Every bone along X (the Bandai convention): collapsed.
  Skeleton line = human;
  for (int j = 1; j < line.num_joints(); ++j) line.offsets[j] = {line.offsets[j].norm(), 0, 0};
  for (auto& e : line.end_sites) e.offset = {e.offset.norm(), 0, 0};
  EXPECT_FALSE(IsPlausibleRestPose(line, Motion()));
  // Legs pointing up (bones along +Y): upside down.
  EXPECT_FALSE(IsPlausibleRestPose(Turned(human, AxisRotation(0, 180)), Motion()));
}

TEST(CanonicalTest, CanonicalRejectsAMotionOfAnotherRig) {
  const Skeleton s = Human();
  Motion m = Motion::RestPose(s, 2, 30);
  m.num_joints = 3;
  EXPECT_FALSE(MakeCanonicalRig(s, m, DefaultRigProfile()).ok());
  auto rig = MakeCanonicalRig(s, Motion(), DefaultRigProfile());
  ASSERT_TRUE(rig.ok());
  EXPECT_THROW(ToCanonical(*rig, m, 0.0), std::invalid_argument);
  EXPECT_THROW(FromCanonical(*rig, m, 0.0), std::invalid_argument);
  // A one-joint rig has no height.
  Skeleton dot;
  dot.names = {"Root"};
  dot.parents = {-1};
  dot.offsets = {Eigen::Vector3d::Zero()};
  dot.channels = {kSix};
  auto none = MakeCanonicalRig(dot, Motion(), DefaultRigProfile());
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("vertical extent"), std::string::npos);
}

TEST(CanonicalTest, ForwardOverrideAlongUpFallsBackToDetection) {
  RigProfile profile;
  profile.forward = Eigen::Vector3d::UnitY();
  auto rig = MakeCanonicalRig(Human(), Motion(), profile);
  ASSERT_TRUE(rig.ok());
  EXPECT_EQ(rig->forward_source, "sides");
  EXPECT_TRUE(rig->source_to_canonical.allFinite());
}

TEST(CanonicalTest, GroundTravelOfAnInPlaceWalkPointsForward) {
  // Root still, the foot tip slides backward (-Z) while it is the lowest point.
  Skeleton s;
  s.names = {"Body", "Leg_L", "Leg_R"};
  s.parents = {-1, 0, 0};
  s.offsets = {{0, 1, 0}, {0.2, -1, 0}, {-0.2, -0.9, 0}};
  s.channels = {kSix, kSix, kSix};
  Motion m = Motion::RestPose(s, 5, 30);
  for (int t = 0; t < 5; ++t) m.translation(t, 1) = s.offsets[1] + Eigen::Vector3d(0, 0, -0.1 * t);
  const Eigen::Vector3d travel = EstimateGroundTravel(s, m);
  EXPECT_NEAR(travel.z(), 0.4, 1e-12);
  EXPECT_NEAR(travel.x(), 0.0, 1e-12);
}

// ---- Example rigs shipped in the repository, then the shared set (skipped without it). ----

std::vector<RigProfile> Profiles();

TEST(CanonicalExamplesTest, EveryExampleRigMatchesAProfileAndRoundTrips) {
  const std::vector<RigProfile> profiles = Profiles();
  int checked = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs")) {
    if (entry.path().extension() != ".bvh") continue;
    auto bvh = ReadBvhFile(entry.path().string());
    ASSERT_TRUE(bvh.ok()) << bvh.status().message();
    const RigProfile* profile = FindRigProfile(profiles, bvh->skeleton);
    ASSERT_NE(profile, nullptr) << entry.path() << " matches no shipped profile";
    auto rig = MakeCanonicalRig(bvh->skeleton, bvh->motion, *profile);
    ASSERT_TRUE(rig.ok()) << entry.path() << ": " << rig.status().message();
    const double ground = EstimateGroundLevel(*rig, bvh->motion);
    const Motion canonical = ToCanonical(*rig, bvh->motion, ground);
    const Motion back = FromCanonical(*rig, canonical, ground);
    EXPECT_LT(MaxWorldError(bvh->skeleton, bvh->motion, back, rig->motion_root) / rig->height, 1e-9)
        << entry.path();
    const double heading = HeadingAngle(canonical.rotation(0, 0) * Eigen::Vector3d::UnitZ());
    const Eigen::Vector3d travel =
        AxisRotation(1, -heading * 180.0 / M_PI) * EstimateGroundTravel(rig->skeleton, canonical);
    if (travel.norm() > 0.02) {
      EXPECT_LT(std::abs(std::atan2(travel.x(), travel.z())), M_PI / 4)
          << entry.path() << " (" << profile->name << ") travels toward " << travel.transpose();
    }
    ++checked;
  }
  EXPECT_GE(checked, 7);
}

// ---- Real data: every rig of the shared set (skipped without it). ----

struct ManifestClip {
  std::string file, skeleton;
};

std::vector<ManifestClip> Manifest() {
  std::vector<ManifestClip> clips;
  auto manifest = ReadManifest(std::string(ANYRIG_SHARED_DIR) + "/data/manifest.jsonl");
  if (!manifest.ok()) return clips;
  for (const ManifestEntry& e : *manifest) clips.push_back({e.file, e.skeleton});
  return clips;
}

std::vector<RigProfile> Profiles() {
  auto profiles = LoadRigProfiles(std::string(ANYRIG_SOURCE_DIR) + "/configs/rigs");
  EXPECT_TRUE(profiles.ok()) << profiles.status().message();
  return profiles.ok() ? *profiles : std::vector<RigProfile>();
}

TEST(CanonicalRealDataTest, EveryRigRoundTripsOneClipExactly) {
  const std::vector<ManifestClip> clips = Manifest();
  if (clips.empty()) GTEST_SKIP() << "no shared data";
  const std::vector<RigProfile> profiles = Profiles();
  // One clip of each rig, a walk or an idle where it has one (what a user brings; a rig's first
  // clip is often its death, which ends lying down).
  std::map<std::string, ManifestClip> chosen;
  for (const ManifestClip& clip : clips) {
    const bool plain = clip.file.find("Walk") != std::string::npos ||
                       clip.file.find("walk") != std::string::npos ||
                       clip.file.find("Idle") != std::string::npos;
    auto [it, added] = chosen.try_emplace(clip.skeleton, clip);
    if (!added && plain && it->second.file.find("Walk") == std::string::npos &&
        it->second.file.find("walk") == std::string::npos &&
        it->second.file.find("Idle") == std::string::npos) {
      it->second = clip;
    }
  }
  std::set<std::string> done;
  for (const auto& [name, clip] : chosen) {
    done.insert(name);
    auto bvh = ReadBvhFile(std::string(ANYRIG_SHARED_DIR) + "/data/" + clip.file);
    ASSERT_TRUE(bvh.ok()) << bvh.status().message();
    // The standing intake training uses: the profile's facts where the rig has one.
    const RigProfile* found = FindRigProfileByName(profiles, clip.skeleton);
    if (found != nullptr) EXPECT_TRUE(found->Matches(bvh->skeleton)) << clip.skeleton;
    const RigProfile profile = StandingIntake(found != nullptr ? *found : DefaultRigProfile());
    Motion motion = bvh->motion;
    motion.num_frames = std::min(motion.num_frames, 60);
    motion.rotations.resize(static_cast<size_t>(motion.num_frames) * motion.num_joints);
    motion.translations.resize(motion.rotations.size());
    auto rig = MakeCanonicalRig(bvh->skeleton, motion, profile);
    ASSERT_TRUE(rig.ok()) << clip.file << ": " << rig.status().message();
    const double ground = EstimateGroundLevel(*rig, motion);
    const Motion back = FromCanonical(*rig, ToCanonical(*rig, motion, ground), ground);
    EXPECT_LT(MaxWorldError(bvh->skeleton, motion, back, rig->motion_root) / rig->height, 1e-9)
        << clip.file;
    EXPECT_TRUE(rig->up.isApprox(Eigen::Vector3d::UnitY()))
        << clip.skeleton << " (" << rig->up_source << ")";
  }
  EXPECT_EQ(done.size(), 69u);
}

TEST(CanonicalRealDataTest, EveryWalkAndRunClipMovesTowardPlusZ) {
  const std::vector<ManifestClip> clips = Manifest();
  if (clips.empty()) GTEST_SKIP() << "no shared data";
  const std::vector<RigProfile> profiles = Profiles();
  int checked = 0;
  for (const ManifestClip& clip : clips) {
    const std::string stem = std::filesystem::path(clip.file).stem().string();
    const bool forward =
        stem.find("_walk_") != std::string::npos || stem.find("_run_") != std::string::npos ||
        stem.find("__Walk") != std::string::npos || stem.find("_Walk") != std::string::npos ||
        stem.find("__Run") != std::string::npos || stem.find("_Run") != std::string::npos;
    // Snakes slither with a still lowest point: no foot slide to read the travel from.
    bool straight = forward;
    // The crab walks sideways, the slime has no feet to slide; the Skeleton enemy's L_ joints are on its right (its names lie
    // about the sides, so its facing comes out backward: noted in results/unseen_rigs.md).
    for (const char* other : {"Holding", "Snake", "Slime", "Crab", "Skeleton__", "back",  "Back",   "turn",   "Turn", "Trun",
                              "left",    "Left",  "right", "Right",  "Change", "Stop", "Side",
                              "Hop",     "Leap",  "Jump",  "Crouch", "Stand",  "Crawl"}) {
      straight = straight && stem.find(other) == std::string::npos;
    }
    if (!straight) continue;
    auto bvh = ReadBvhFile(std::string(ANYRIG_SHARED_DIR) + "/data/" + clip.file);
    ASSERT_TRUE(bvh.ok()) << bvh.status().message();
    const RigProfile* found = FindRigProfileByName(profiles, clip.skeleton);
    const RigProfile profile = StandingIntake(found != nullptr ? *found : DefaultRigProfile());
    auto rig = MakeCanonicalRig(bvh->skeleton, bvh->motion, profile);
    ASSERT_TRUE(rig.ok()) << clip.file << ": " << rig.status().message();
    const double ground = EstimateGroundLevel(*rig, bvh->motion);
    const Motion canonical = ToCanonical(*rig, bvh->motion, ground);
    const Motion back = FromCanonical(*rig, canonical, ground);
    EXPECT_LT(MaxWorldError(bvh->skeleton, bvh->motion, back, rig->motion_root) / rig->height, 1e-9)
        << clip.file;
    // Mocap takes start facing anywhere: measure travel in the frame-0 facing of the root
    // (the root's forward axis is the reference pose's, so this checks the detected forward).
    const double heading = HeadingAngle(canonical.rotation(0, 0) * Eigen::Vector3d::UnitZ());
    const Eigen::Vector3d travel =
        AxisRotation(1, -heading * 180.0 / M_PI) * EstimateGroundTravel(rig->skeleton, canonical);
    ASSERT_GT(travel.norm(), 0.02) << clip.file;
    EXPECT_LT(std::abs(std::atan2(travel.x(), travel.z())), M_PI / 4)
        << clip.file << " travels toward " << travel.transpose();
    ++checked;
  }
  EXPECT_GT(checked, 40);
}

// ---- The standing intake: the same motion, however the file is written ----------------

RigProfile StandingProfile() {
  RigProfile p = DefaultRigProfile();
  p.reference_pose.kind = ReferencePoseKind::kStanding;
  return p;
}

BvhFile ReadExample(const std::string& name) {
  Result<BvhFile> bvh = ReadBvhFile(std::string(ANYRIG_SOURCE_DIR) + "/examples/rigs/" + name);
  EXPECT_TRUE(bvh.ok()) << bvh.status().message();
  return bvh.ok() ? std::move(bvh).value() : BvhFile{};
}

// The clip with `pose` as its rest pose (same world motion).
BvhFile WithRestPose(const BvhFile& in, const Pose& pose) {
  Result<RebasedRig> rebased = RebasedRig::Create(in.skeleton, pose);
  EXPECT_TRUE(rebased.ok()) << rebased.status().message();
  BvhFile out;
  out.skeleton = rebased->rebased();
  out.motion = rebased->ToRebased(in.motion);
  return out;
}

// A rest pose whose every joint points its first child (or End Site) along +X.
Pose AllBonesAlongX(const Skeleton& s) {
  std::vector<Eigen::Quaterniond> world(s.num_joints());
  Pose pose = RestPose(s);
  for (int j = 0; j < s.num_joints(); ++j) {
    Eigen::Vector3d bone = Eigen::Vector3d::Zero();
    const std::vector<int> children = s.Children(j);
    if (!children.empty()) bone = s.offsets[children[0]];
    for (const EndSite& e : s.end_sites) {
      if (children.empty() && e.parent == j) bone = e.offset;
    }
    world[j] = bone.norm() > 0 ? Eigen::Quaterniond::FromTwoVectors(bone, Eigen::Vector3d::UnitX())
                               : Eigen::Quaterniond::Identity();
    const int p = s.parents[j];
    pose.rotations[j] = p < 0 ? world[j] : world[p].conjugate() * world[j];
  }
  return pose;
}

// Every joint turned by a random rotation of up to `degrees` (a T-pose, an A-pose, arms down:
// one rest pose or another of the same rig).
Pose RandomPose(const Skeleton& s, double degrees, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> angle(-degrees * M_PI / 180, degrees * M_PI / 180);
  Pose pose = RestPose(s);
  for (int j = 0; j < s.num_joints(); ++j) {
    const Eigen::Vector3d axis = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    pose.rotations[j] = Eigen::Quaterniond(Eigen::AngleAxisd(angle(rng), axis));
  }
  return pose;
}

// The file with Z up: the whole world turned a quarter about X (Y -> Z).
BvhFile ZUp(BvhFile f) {
  const Eigen::Quaterniond g(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
  f.skeleton.offsets[0] = g * f.skeleton.offsets[0];
  for (int t = 0; t < f.motion.num_frames; ++t) {
    f.motion.rotation(t, 0) = g * f.motion.rotation(t, 0);
    f.motion.translation(t, 0) = g * f.motion.translation(t, 0);
  }
  return f;
}

BvhFile Scaled(BvhFile f, double k) {
  for (auto& o : f.skeleton.offsets) o *= k;
  for (auto& e : f.skeleton.end_sites) e.offset *= k;
  for (auto& t : f.motion.translations) t *= k;
  return f;
}

// Another naming convention: Hand_L -> LeftHand, LeftArm -> Arm_L, each behind a "rig:" prefix.
BvhFile Renamed(BvhFile f) {
  for (std::string& n : f.skeleton.names) {
    std::string r = n;
    if (r.size() > 2 && r.compare(r.size() - 2, 2, "_L") == 0) r = "Left" + r.substr(0, r.size() - 2);
    else if (r.size() > 2 && r.compare(r.size() - 2, 2, "_R") == 0) r = "Right" + r.substr(0, r.size() - 2);
    else if (r.rfind("Left", 0) == 0) r = r.substr(4) + "_L";
    else if (r.rfind("Right", 0) == 0) r = r.substr(5) + "_R";
    n = "rig:" + r;
  }
  return f;
}

// Written as a BVH file and read back, as a user's export would arrive.
BvhFile ThroughText(const BvhFile& f, const std::string& euler_order = "") {
  BvhWriteOptions options;
  options.euler_order = euler_order;
  options.precision = 9;
  Result<BvhFile> back = ReadBvhString(WriteBvhString(f.skeleton, f.motion, options), "rewritten");
  EXPECT_TRUE(back.ok()) << back.status().message();
  return back.ok() ? std::move(back).value() : BvhFile{};
}

Result<FeatureClip> StandingFeatures(const BvhFile& f) {
  return EncodeClip(f.skeleton, f.motion, StandingProfile(), "clip");
}

double LargestFeatureDifference(const FeatureClip& a, const FeatureClip& b) {
  EXPECT_EQ(a.features.values.size(), b.features.values.size());
  if (a.features.values.size() != b.features.values.size()) return 1e300;
  double worst = 0;
  for (size_t i = 0; i < a.features.values.size(); ++i) {
    worst = std::max(worst, std::abs(a.features.values[i] - b.features.values[i]));
  }
  return worst;
}

TEST(StandingIntakeTest, TheSameMotionReachesTheSameFeaturesHoweverTheFileIsWritten) {
  // Real clips: Bandai (bones along X, 6 channels everywhere), CMU (a T-pose rest), ACCAD,
  // a quadruped and a spider.
  for (const char* name : {"human_bandai_walk.bvh", "human_cmu_walk.bvh", "human_accad_walk.bvh",
                           "fox_walk.bvh", "spider_walk.bvh"}) {
    SCOPED_TRACE(name);
    const BvhFile original = ReadExample(name);
    auto reference = StandingFeatures(original);
    ASSERT_TRUE(reference.ok()) << reference.status().message();
    EXPECT_EQ(reference->rig.reference_source.rfind("standing", 0), 0u);
    const std::vector<std::pair<std::string, BvhFile>> rewrites = {
        {"rest = frame 7", ThroughText(WithRestPose(original, PoseAtFrame(original.motion, 7)))},
        {"rest = every bone along +X", ThroughText(WithRestPose(original, AllBonesAlongX(original.skeleton)))},
        {"rest = random 90 degrees", ThroughText(WithRestPose(original, RandomPose(original.skeleton, 90, 3)))},
        {"Z up", ThroughText(ZUp(original))},
        {"metres", ThroughText(Scaled(original, 0.01))},
        {"inches", ThroughText(Scaled(original, 1 / 2.54))},
        {"Euler XYZ", ThroughText(original, "XYZ")},
        {"Euler YXZ", ThroughText(original, "YXZ")},
        {"names", ThroughText(Renamed(original))},
        {"all at once",
         ThroughText(Renamed(Scaled(ZUp(WithRestPose(original, RandomPose(original.skeleton, 60, 5))), 0.01)),
                     "XZY")},
    };
    for (const auto& [how, rewritten] : rewrites) {
      auto features = StandingFeatures(rewritten);
      ASSERT_TRUE(features.ok()) << how << ": " << features.status().message();
      EXPECT_LT(LargestFeatureDifference(*reference, *features), 1e-4) << how;
    }
    // The profile-free intake of before (rest where plausible, else frame 0) is not invariant:
    // its features move with the rest pose.
    auto old_a = EncodeClip(original.skeleton, original.motion, DefaultRigProfile(), "a");
    const BvhFile turned = ThroughText(WithRestPose(original, RandomPose(original.skeleton, 90, 3)));
    auto old_b = EncodeClip(turned.skeleton, turned.motion, DefaultRigProfile(), "b");
    ASSERT_TRUE(old_a.ok() && old_b.ok());
    if (old_a->rig.reference_source == "rest") {
      EXPECT_GT(LargestFeatureDifference(*old_a, *old_b), 1e-2);
    }
  }
}

TEST(StandingIntakeTest, LimbsHangAndTheRigStandsOnItsLegs) {
  // The CMU walk's rest pose is a T-pose; its standing reference hangs the arms.
  const BvhFile cmu = ReadExample("human_cmu_walk.bvh");
  auto rig = MakeCanonicalRig(cmu.skeleton, cmu.motion, StandingProfile());
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  EXPECT_EQ(rig->reference_source.rfind("standing", 0), 0u) << rig->reference_source;
  EXPECT_NE(rig->up_source.find("legs"), std::string::npos) << rig->up_source;
  const WorldMotion rest = RestPoseWorld(rig->skeleton);  // canonical: the reference pose
  auto at = [&](const std::string& name) {
    const int j = rig->skeleton.Find(name);
    EXPECT_GE(j, 0) << name;
    return j >= 0 ? rest.positions[j] : Eigen::Vector3d::Zero();
  };
  for (const char* side : {"Left", "Right"}) {
    const Eigen::Vector3d shoulder = at(std::string(side) + "Arm");
    const Eigen::Vector3d hand = at(std::string(side) + "Hand");
    // hanging: the hand well below the shoulder, not out to the side
    EXPECT_LT(hand.y() - shoulder.y(), -0.25) << side;
    EXPECT_LT(std::abs(hand.x() - shoulder.x()), 0.08) << side;
    const Eigen::Vector3d hip = at(std::string(side) + "UpLeg");
    const Eigen::Vector3d ankle = at(std::string(side) + "Foot");
    EXPECT_LT(ankle.y() - hip.y(), -0.35) << side;
  }
  // A rig file with no motion gets its rest pose, straightened: the T-pose arms come down too.
  Motion none;
  none.num_joints = cmu.skeleton.num_joints();
  auto bare = MakeCanonicalRig(cmu.skeleton, none, StandingProfile());
  ASSERT_TRUE(bare.ok()) << bare.status().message();
  const WorldMotion bare_rest = RestPoseWorld(bare->skeleton);
  const int l_arm = bare->skeleton.Find("LeftArm"), l_hand = bare->skeleton.Find("LeftHand");
  EXPECT_LT(bare_rest.positions[l_hand].y() - bare_rest.positions[l_arm].y(), -0.25);
}

TEST(StandingIntakeTest, APinnedProfileFillsJointsItLacksWithAWarning) {
  // A profile pinned on a rig, met by the same rig with an extra finger joint.
  const BvhFile cmu = ReadExample("human_cmu_walk.bvh");
  RigProfile pinned = DefaultRigProfile();
  pinned.reference_pose = PinPose(cmu.skeleton, RestPose(cmu.skeleton), EulerOrder{2, 0, 1}, "rest");
  BvhFile fingers = cmu;
  const int hand = fingers.skeleton.Find("LeftHand");
  ASSERT_GE(hand, 0);
  fingers.skeleton.names.push_back("LFingers");
  fingers.skeleton.parents.push_back(hand);
  fingers.skeleton.offsets.push_back(Eigen::Vector3d(1, 0, 0));
  fingers.skeleton.channels.push_back(kThree);
  Motion m;
  m.fps = cmu.motion.fps;
  m.num_frames = cmu.motion.num_frames;
  m.num_joints = fingers.skeleton.num_joints();
  for (int t = 0; t < m.num_frames; ++t) {
    for (int j = 0; j < cmu.motion.num_joints; ++j) {
      m.rotations.push_back(cmu.motion.rotation(t, j));
      m.translations.push_back(cmu.motion.translation(t, j));
    }
    m.rotations.push_back(Eigen::Quaterniond::Identity());
    m.translations.push_back(fingers.skeleton.offsets.back());
  }
  auto rig = MakeCanonicalRig(fingers.skeleton, m, pinned);
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  ASSERT_EQ(rig->warnings.size(), 1u);
  EXPECT_NE(rig->warnings[0].find("LFingers"), std::string::npos) << rig->warnings[0];
  EXPECT_NE(rig->warnings[0].find("rest rotation"), std::string::npos) << rig->warnings[0];
}

TEST(StandingIntakeTest, EveryThirdPartyBenchmarkFileReadsAndStands) {
  // bench/unseen_rigs/files: other exporters' conventions (Z up, metres, CR LF, no End Site,
  // a static clip, bones along local X). Those kept out of git by their licence are skipped.
  int read = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(ANYRIG_SOURCE_DIR) +
                                                               "/bench/unseen_rigs/files")) {
    if (entry.path().extension() != ".bvh") continue;
    SCOPED_TRACE(entry.path().filename().string());
    auto bvh = ReadBvhFile(entry.path().string());
    ASSERT_TRUE(bvh.ok()) << bvh.status().message();
    auto clip = EncodeClip(bvh->skeleton, bvh->motion, StandingProfile(), entry.path().string());
    ASSERT_TRUE(clip.ok()) << clip.status().message();
    EXPECT_EQ(clip->rig.reference_source.rfind("standing", 0), 0u);
    for (double v : clip->features.values) ASSERT_TRUE(std::isfinite(v));
    ++read;
  }
  EXPECT_GE(read, 8);
}

}  // namespace
}  // namespace anyrig
