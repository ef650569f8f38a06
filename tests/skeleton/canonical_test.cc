#include "skeleton/canonical.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "skeleton/bvh.h"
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
  std::set<std::string> done;
  for (const ManifestClip& clip : clips) {
    if (!done.insert(clip.skeleton).second) continue;
    auto bvh = ReadBvhFile(std::string(ANYRIG_SHARED_DIR) + "/data/" + clip.file);
    ASSERT_TRUE(bvh.ok()) << bvh.status().message();
    const RigProfile* profile = FindRigProfileByName(profiles, clip.skeleton);
    ASSERT_NE(profile, nullptr) << "no profile for " << clip.skeleton;
    EXPECT_TRUE(profile->Matches(bvh->skeleton)) << clip.skeleton;
    Motion motion = bvh->motion;
    motion.num_frames = std::min(motion.num_frames, 60);
    motion.rotations.resize(static_cast<size_t>(motion.num_frames) * motion.num_joints);
    motion.translations.resize(motion.rotations.size());
    auto rig = MakeCanonicalRig(bvh->skeleton, motion, *profile);
    ASSERT_TRUE(rig.ok()) << clip.file << ": " << rig.status().message();
    const double ground = EstimateGroundLevel(*rig, motion);
    const Motion back = FromCanonical(*rig, ToCanonical(*rig, motion, ground), ground);
    EXPECT_LT(MaxWorldError(bvh->skeleton, motion, back, rig->motion_root) / rig->height, 1e-9)
        << clip.file;
    EXPECT_TRUE(rig->up.isApprox(Eigen::Vector3d::UnitY())) << clip.skeleton;
  }
  EXPECT_EQ(done.size(), 39u);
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
    for (const char* other : {"Holding", "Snake", "back",  "Back",   "turn",   "Turn", "Trun",
                              "left",    "Left",  "right", "Right",  "Change", "Stop", "Side",
                              "Hop",     "Leap",  "Jump",  "Crouch", "Stand",  "Crawl"}) {
      straight = straight && stem.find(other) == std::string::npos;
    }
    if (!straight) continue;
    auto bvh = ReadBvhFile(std::string(ANYRIG_SHARED_DIR) + "/data/" + clip.file);
    ASSERT_TRUE(bvh.ok()) << bvh.status().message();
    const RigProfile* profile = FindRigProfileByName(profiles, clip.skeleton);
    ASSERT_NE(profile, nullptr);
    auto rig = MakeCanonicalRig(bvh->skeleton, bvh->motion, *profile);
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

}  // namespace
}  // namespace anyrig
