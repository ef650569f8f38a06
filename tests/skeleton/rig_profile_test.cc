#include "skeleton/rig_profile.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace anyrig {
namespace {

const char* kProfile = R"(
name: toy
match:
  root: Hips
  joints: 3
  names: [Spine]
cm_per_unit: 5.644
height: 170
up: +Z
forward: [0, -2, 0]
motion_root: Hips
reference_pose:
  note: "toy frame 0"
  euler_order: ZXY
  rotations:
    Hips: [0, 90, 0]
    Spine: [10, 0, 0]
    Head: [0, 0, 0]
  translations:
    Hips: [1, 2, 3]
)";

Skeleton Toy() {
  Skeleton s;
  s.names = {"Hips", "Spine", "Head"};
  s.parents = {-1, 0, 1};
  s.offsets = {{0, 1, 0}, {0, 1, 0}, {0, 1, 0}};
  s.channels = {{Channel::kXposition, Channel::kYposition, Channel::kZposition, Channel::kZrotation,
                 Channel::kXrotation, Channel::kYrotation},
                {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation},
                {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation}};
  return s;
}

TEST(RigProfileTest, ParsesEveryField) {
  auto profile = ParseRigProfile(kProfile, "toy.yaml");
  ASSERT_TRUE(profile.ok()) << profile.status().message();
  EXPECT_EQ(profile->name, "toy");
  ASSERT_EQ(profile->match.size(), 1u);
  EXPECT_EQ(profile->match[0].root, "Hips");
  EXPECT_EQ(profile->match[0].num_joints, 3);
  EXPECT_DOUBLE_EQ(*profile->cm_per_unit, 5.644);
  EXPECT_DOUBLE_EQ(*profile->height, 170.0);
  EXPECT_EQ(*profile->up, Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(*profile->forward, Eigen::Vector3d(0, -1, 0));
  EXPECT_EQ(profile->motion_root, "Hips");
  EXPECT_EQ(profile->reference_pose.kind, ReferencePoseKind::kPinned);
  EXPECT_TRUE(profile->Matches(Toy()));
}

TEST(RigProfileTest, UnknownKeysAreErrorsNamingTheDottedPathAndFile) {
  auto top = ParseRigProfile("name: a\nunits: 3\n", "a.yaml");
  ASSERT_FALSE(top.ok());
  EXPECT_NE(top.status().message().find("a.yaml:2"), std::string::npos) << top.status().message();
  EXPECT_NE(top.status().message().find("'units'"), std::string::npos);
  auto nested = ParseRigProfile("name: a\nreference_pose:\n  from: rest\n  frmae: 2\n", "b.yaml");
  ASSERT_FALSE(nested.ok());
  EXPECT_NE(nested.status().message().find("reference_pose.frmae"), std::string::npos)
      << nested.status().message();
  auto in_list = ParseRigProfile("name: a\nmatch:\n  - root: X\n  - rot: Y\n", "c.yaml");
  ASSERT_FALSE(in_list.ok());
  EXPECT_NE(in_list.status().message().find("match[1].rot"), std::string::npos)
      << in_list.status().message();
}

TEST(RigProfileTest, BadValuesNameTheirKey) {
  for (const auto& [text, key] : std::vector<std::pair<std::string, std::string>>{
           {"name: a\ncm_per_unit: -1\n", "cm_per_unit"},
           {"name: a\nheight: 0\n", "height"},
           {"name: a\nheight: tall\n", "height"},
           {"name: a\nup: sideways\n", "up"},
           {"name: a\nup: +Y\nforward: -Y\n", "forward"},
           {"name: a\nmatch: {joints: many}\n", "match.joints"},
           {"name: a\nreference_pose: {from: somewhere}\n", "reference_pose.from"},
           {"name: a\nreference_pose: {rotations: {Hips: [1, 2]}}\n",
            "reference_pose.rotations.Hips"},
           {"name: a\nreference_pose: {euler_order: XXY}\n", "reference_pose.euler_order"},
           {"cm_per_unit: 1\n", "name"},
       }) {
    auto profile = ParseRigProfile(text, "p.yaml");
    ASSERT_FALSE(profile.ok()) << text;
    EXPECT_NE(profile.status().message().find("'" + key + "'"), std::string::npos)
        << profile.status().message();
  }
  auto syntax = ParseRigProfile("name: [unclosed\n", "s.yaml");
  ASSERT_FALSE(syntax.ok());
  EXPECT_NE(syntax.status().message().find("s.yaml:"), std::string::npos);
}

TEST(RigProfileTest, YamlRoundTrips) {
  auto profile = ParseRigProfile(kProfile, "toy.yaml");
  ASSERT_TRUE(profile.ok());
  auto again = ParseRigProfile(RigProfileToYaml(*profile), "again.yaml");
  ASSERT_TRUE(again.ok()) << again.status().message() << "\n" << RigProfileToYaml(*profile);
  EXPECT_EQ(RigProfileToYaml(*again), RigProfileToYaml(*profile));
  EXPECT_EQ(again->reference_pose.rotations_deg.at("Hips"), Eigen::Vector3d(0, 90, 0));
  // An empty rule and a frame reference survive too.
  RigProfile other;
  other.name = "other";
  other.match.push_back({});
  other.reference_pose.kind = ReferencePoseKind::kFrame;
  other.reference_pose.frame = 7;
  auto parsed = ParseRigProfile(RigProfileToYaml(other), "other.yaml");
  ASSERT_TRUE(parsed.ok()) << parsed.status().message() << "\n" << RigProfileToYaml(other);
  ASSERT_EQ(parsed->match.size(), 1u);
  EXPECT_EQ(parsed->reference_pose.kind, ReferencePoseKind::kFrame);
  EXPECT_EQ(parsed->reference_pose.frame, 7);
}

TEST(RigProfileTest, PinnedPoseResolvesAndPinPoseInverts) {
  const Skeleton s = Toy();
  auto profile = ParseRigProfile(kProfile, "toy.yaml");
  ASSERT_TRUE(profile.ok());
  auto pose = ResolvePinnedOrFramePose(profile->reference_pose, s, Motion());
  ASSERT_TRUE(pose.ok()) << pose.status().message();
  EXPECT_EQ(pose->translations[0], Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(pose->translations[1], s.offsets[1]);
  const ReferencePoseSpec pinned = PinPose(s, *pose, {2, 0, 1}, "again");
  auto back = ResolvePinnedOrFramePose(pinned, s, Motion());
  ASSERT_TRUE(back.ok());
  for (int j = 0; j < 3; ++j) {
    EXPECT_LT(back->rotations[j].angularDistance(pose->rotations[j]), 1e-12);
    EXPECT_LT((back->translations[j] - pose->translations[j]).norm(), 1e-12);
  }
  EXPECT_EQ(pinned.translations.size(), 1u);  // only where it leaves the OFFSET
  // A joint the pinned pose lacks (a rig with more joints than the profile's) keeps its rest
  // rotation, with a warning that names it; a joint the rig lacks is an error.
  ReferencePoseSpec missing = profile->reference_pose;
  missing.rotations_deg.erase("Head");
  std::vector<std::string> warnings;
  auto no_head = ResolvePinnedOrFramePose(missing, s, Motion(), &warnings);
  ASSERT_TRUE(no_head.ok()) << no_head.status().message();
  EXPECT_TRUE(no_head->rotations[s.Find("Head")].isApprox(Eigen::Quaterniond::Identity()));
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("Head"), std::string::npos) << warnings[0];
  ReferencePoseSpec extra = profile->reference_pose;
  extra.rotations_deg["Tail"] = Eigen::Vector3d::Zero();
  EXPECT_FALSE(ResolvePinnedOrFramePose(extra, s, Motion()).ok());
  ReferencePoseSpec frame;
  frame.kind = ReferencePoseKind::kFrame;
  frame.frame = 3;
  EXPECT_FALSE(ResolvePinnedOrFramePose(frame, s, Motion::RestPose(s, 2, 30)).ok());
}

TEST(RigProfileTest, FindsTheMostSpecificMatch) {
  const Skeleton s = Toy();
  RigProfile loose;
  loose.name = "loose";
  loose.match.push_back({});
  loose.match[0].root = "Hips";
  RigProfile tight = loose;
  tight.name = "tight";
  tight.match[0].num_joints = 3;
  tight.match[0].joint_names = {"Head"};
  RigProfile wrong = tight;
  wrong.name = "wrong";
  wrong.match[0].joint_names = {"Tail"};
  RigProfile boxed = loose;
  boxed.name = "boxed";
  boxed.match[0].rest_extent = RestExtent(s) * 1.5;  // a different-sized rig
  const std::vector<RigProfile> profiles = {loose, wrong, tight, boxed};
  const RigProfile* found = FindRigProfile(profiles, s);
  ASSERT_NE(found, nullptr);
  EXPECT_EQ(found->name, "tight");
  EXPECT_EQ(FindRigProfileByName(profiles, "boxed")->name, "boxed");
  EXPECT_FALSE(boxed.Matches(s));
  EXPECT_EQ(FindRigProfile({wrong}, s), nullptr);
  EXPECT_EQ(RestExtent(s), Eigen::Vector3d(0, 2, 0));
  EXPECT_EQ(DefaultRigProfile().reference_pose.kind, ReferencePoseKind::kAuto);
}

TEST(RigProfileTest, LoadsAFolderAndRejectsDuplicateNames) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("rig_profile_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "a.yaml") << "name: a\n";
  std::ofstream(dir / "b.yml") << "name: b\n";
  std::ofstream(dir / "notes.txt") << "not a profile\n";
  auto both = LoadRigProfiles(dir.string());
  ASSERT_TRUE(both.ok()) << both.status().message();
  ASSERT_EQ(both->size(), 2u);
  EXPECT_EQ((*both)[0].name, "a");
  EXPECT_EQ((*both)[0].file, (dir / "a.yaml").string());
  std::ofstream(dir / "c.yaml") << "name: a\n";
  auto dup = LoadRigProfiles(dir.string());
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.status().message().find("c.yaml"), std::string::npos);
  EXPECT_FALSE(LoadRigProfile((dir / "missing.yaml").string()).ok());
  std::filesystem::remove_all(dir);
  EXPECT_FALSE(LoadRigProfiles(dir.string()).ok());
}

TEST(RigProfileTest, ShippedProfilesLoad) {
  auto profiles = LoadRigProfiles(std::string(ANYRIG_SOURCE_DIR) + "/configs/rigs");
  ASSERT_TRUE(profiles.ok()) << profiles.status().message();
  EXPECT_EQ(profiles->size(), 42u);  // every manifest skeleton, CMU with one per naming
}

}  // namespace
}  // namespace anyrig
