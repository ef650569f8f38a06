// Rig preparation for the network: the describer's joint descriptions and their embeddings
// (keyed as the training corpus keys its rigs), rig tensors that need embeddings of the
// model's size, and the rig profile chosen for a skeleton.
#include "pipeline/network_rig.h"

#include <gtest/gtest.h>

#include "skeleton/bvh.h"
#include "tests/train/train_test_util.h"

namespace anyrig::pipeline {
namespace {

using testing_support::Encoder;
using testing_support::ExampleCorpus;
using testing_support::ExampleRig;
using testing_support::ExampleStats;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(NetworkRigTest, RigTensorsNeedEmbeddingsOfTheModelsSize) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const NetworkRig& rig = ExampleCorpus().rigs[0];
  auto bad = MakeRigTensors(rig, ExampleStats(), 256);
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(Contains(bad.status().message(), rig.name)) << bad.status().message();
  EXPECT_TRUE(Contains(bad.status().message(), "expected")) << bad.status().message();
}

TEST(NetworkRigTest, PrepareRigDescribesAndEmbedsEveryJoint) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  auto bvh = ReadBvhFile(ExampleRig("spider_walk.bvh"));
  ASSERT_TRUE(bvh.ok());
  auto profiles = LoadRigProfiles(DefaultProfilesDir());
  ASSERT_TRUE(profiles.ok());
  const RigProfile profile = ChooseRigProfile(*profiles, bvh->skeleton);
  auto canonical = MakeCanonicalRig(bvh->skeleton, bvh->motion, profile);
  ASSERT_TRUE(canonical.ok()) << canonical.status().message();
  auto rig = PrepareRig(*canonical, "spider", "arachnid", Encoder());
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  const int J = canonical->skeleton.num_joints();
  EXPECT_EQ(rig->name, "spider");
  EXPECT_EQ(rig->family, "arachnid");
  EXPECT_EQ(rig->descriptions.size(), static_cast<size_t>(J));
  EXPECT_EQ(rig->text.size(), static_cast<size_t>(J) * 512);
  EXPECT_EQ(rig->key.size(), 16u);
  EXPECT_EQ(
      rig->key,
      ExampleCorpus().rigs[testing_support::ClipIndex(ExampleCorpus(), "spider_walk.bvh")].key);
  auto none = PrepareRig(*canonical, "spider", "", nullptr);
  ASSERT_FALSE(none.ok());
}

TEST(NetworkRigTest, ChooseRigProfilePrefersTheNamedOneWhenItFits) {
  auto profiles = LoadRigProfiles(DefaultProfilesDir());
  ASSERT_TRUE(profiles.ok());
  ASSERT_FALSE(profiles->empty());
  auto bvh = ReadBvhFile(ExampleRig("human_cmu_walk.bvh"));
  ASSERT_TRUE(bvh.ok());
  const RigProfile by_structure = ChooseRigProfile(*profiles, bvh->skeleton);
  EXPECT_EQ(ChooseRigProfile(*profiles, bvh->skeleton, "no such profile").name, by_structure.name);
  EXPECT_EQ(ChooseRigProfile(*profiles, bvh->skeleton, by_structure.name).name, by_structure.name);
  EXPECT_EQ(ChooseRigProfile({}, bvh->skeleton).name, DefaultRigProfile().name);
}

}  // namespace
}  // namespace anyrig::pipeline
