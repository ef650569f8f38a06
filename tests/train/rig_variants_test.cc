// Rig variants for the retargeting loss, on the real example rigs: the variant rig is a
// valid canonical rig of height 1 with the joints it should have, the same seed gives the
// same variants, and the motion on it is the base motion (same local rotations, inserted
// joints at rest, feet where the base's are). A reference-pose variant carries the same world
// motion (scaled to height 1) with other local rotations.
#include "train/rig_variants.h"

#include <gtest/gtest.h>

#include <set>

#include "skeleton/canonical.h"
#include "skeleton/kinematics.h"
#include "skeleton/rotation.h"
#include "tests/train/train_test_util.h"
#include "train/sampler.h"

namespace anyrig::train {
namespace {

using testing_support::ExampleCorpus;
using testing_support::ExampleStats;

double VerticalRestExtent(const Skeleton& s) {
  const WorldMotion rest = RestPoseWorld(s);
  double lo = 1e300, hi = -1e300;
  for (const auto& p : rest.positions) lo = std::min(lo, p.y()), hi = std::max(hi, p.y());
  for (const auto& p : rest.end_sites) lo = std::min(lo, p.y()), hi = std::max(hi, p.y());
  return hi - lo;
}

class RigVariantsTest : public ::testing::Test {
 protected:
  void SetUp() override { ANYRIG_REQUIRE_TEXT_ENCODER(); }
};

TEST_F(RigVariantsTest, VariantsAreValidRigsOfTheBaseHeightAndFollowTheSeed) {
  const Corpus& corpus = ExampleCorpus();
  auto a = MakeVariantRigs(corpus, 4, 7, ExampleStats(), 512, testing_support::Encoder());
  auto b = MakeVariantRigs(corpus, 4, 7, ExampleStats(), 512, testing_support::Encoder());
  auto c = MakeVariantRigs(corpus, 4, 8, ExampleStats(), 512, testing_support::Encoder());
  ASSERT_TRUE(a.ok()) << a.status().message();
  ASSERT_TRUE(b.ok() && c.ok());
  ASSERT_EQ(a->size(), corpus.rigs.size());
  int inserted = 0, renamed = 0, differs = 0;
  for (size_t r = 0; r < corpus.rigs.size(); ++r) {
    const Skeleton& base = corpus.rigs[r].skeleton;
    ASSERT_EQ((*a)[r].size(), 4u);
    for (int k = 0; k < 4; ++k) {
      const VariantRig& v = (*a)[r][k];
      const Skeleton& s = v.rig.skeleton;
      EXPECT_TRUE(s.Validate().ok()) << v.rig.name;
      EXPECT_EQ(v.base, static_cast<int>(r));
      EXPECT_NEAR(VerticalRestExtent(s), VerticalRestExtent(base), 1e-9) << v.rig.name;
      EXPECT_EQ(std::set<std::string>(s.names.begin(), s.names.end()).size(), s.names.size());
      ASSERT_EQ(static_cast<int>(v.source_of.size()), s.num_joints());
      ASSERT_EQ(v.rig.text.size(), static_cast<size_t>(s.num_joints()) * 512);
      EXPECT_EQ(v.tensors.num_joints, s.num_joints());
      const int added = s.num_joints() - base.num_joints();
      EXPECT_EQ(added, static_cast<int>(std::count(v.source_of.begin(), v.source_of.end(), -1)));
      if (k % 2 == 0) {
        EXPECT_EQ(added, 0) << "bone lengths only";
      }
      inserted += added;
      for (int j = 0; j < s.num_joints(); ++j) {
        if (v.source_of[j] >= 0 && s.names[j] != base.names[v.source_of[j]]) ++renamed;
      }
      // bone lengths really change, mirror pairs alike
      double change = 0;
      for (int j = 1; j < s.num_joints(); ++j) {
        if (v.source_of[j] < 0 || v.source_of[s.parents[j]] < 0) continue;
        const double bl = base.offsets[v.source_of[j]].norm();
        if (bl > 1e-6) change = std::max(change, std::abs(s.offsets[j].norm() / bl - 1));
      }
      EXPECT_GT(change, 0.02) << v.rig.name;
      // determinism: the same seed gives the same rig, another seed another one
      EXPECT_EQ(s.names, (*b)[r][k].rig.skeleton.names);
      for (int j = 0; j < s.num_joints(); ++j) {
        EXPECT_EQ(s.offsets[j], (*b)[r][k].rig.skeleton.offsets[j]);
      }
      const Skeleton& other = (*c)[r][k].rig.skeleton;
      if (other.num_joints() != s.num_joints() || (other.offsets[1] - s.offsets[1]).norm() > 1e-9) {
        ++differs;
      }
    }
  }
  EXPECT_GT(inserted, 0);
  EXPECT_GT(renamed, 0);
  EXPECT_GT(differs, 0);
}

TEST_F(RigVariantsTest, TheMotionOnAVariantKeepsTheRotationsAndTheGround) {
  const Corpus& corpus = ExampleCorpus();
  auto variants = MakeVariantRigs(corpus, 2, 3, ExampleStats(), 512, testing_support::Encoder());
  ASSERT_TRUE(variants.ok()) << variants.status().message();
  const tokenizer::DataConfig data = testing_support::TinyConfig().data;
  FeatureOptions options;
  options.contact_height = data.contact_height;
  options.contact_speed = data.contact_speed;
  for (int ci : {testing_support::ClipIndex(corpus, "human_bandai_walk.bvh"),
                 testing_support::ClipIndex(corpus, "fox_walk.bvh")}) {
    const CorpusClip& clip = corpus.clips[ci];
    const CorpusRig& base = corpus.rigs[clip.rig];
    const int T = std::min(32, clip.frames());
    const torch::Tensor windows = clip.features.narrow(0, 0, T).unsqueeze(0);
    for (const VariantRig& v : (*variants)[clip.rig]) {
      auto f = VariantFeatures(base, v, windows, data.fps, options);
      ASSERT_TRUE(f.ok()) << f.status().message();
      const int VJ = v.rig.skeleton.num_joints();
      ASSERT_EQ(f->sizes(), (std::vector<int64_t>{1, T, VJ, kDynamicFeatureDim}));
      ASSERT_TRUE(torch::isfinite(*f).all().item<bool>());
      const torch::Tensor q = f->narrow(3, kFeatureQ, 6), bq = windows.narrow(3, kFeatureQ, 6);
      for (int k = 0; k < VJ; ++k) {
        const int j = v.source_of[k];
        const torch::Tensor expected = j >= 0 ? bq.select(2, j)
                                              : torch::tensor({1.f, 0.f, 0.f, 0.f, 1.f, 0.f})
                                                    .expand({1, T, 6});
        // root included: the heading is the base's, so is the facing-frame root rotation
        EXPECT_LT((q.select(2, k) - expected).abs().max().item<double>(), 1e-4)
            << v.rig.name << " joint " << v.rig.skeleton.names[k];
      }
      // the lowest points stand on the base's ground: compare the lowest joint height per frame
      const torch::Tensor low = std::get<0>(f->select(3, kFeatureX + 1).min(2));
      const torch::Tensor base_low = std::get<0>(windows.select(3, kFeatureX + 1).min(2));
      EXPECT_LT((low - base_low).abs().median().item<double>(), 0.05) << v.rig.name;
      // contact as much as on the base, within a third (walks plant their feet)
      double contact = 0;  // over the base's joints (an inserted shin joint may touch down too)
      for (int k = 0; k < VJ; ++k) {
        if (v.source_of[k] >= 0) contact += f->select(2, k).select(2, kFeatureC).sum().item<double>();
      }
      const double base_contact = windows.select(3, kFeatureC).sum().item<double>();
      EXPECT_NEAR(contact, base_contact, base_contact / 3 + 2) << v.rig.name;
    }
  }
}

TEST_F(RigVariantsTest, AReferencePoseVariantCarriesTheSameWorldMotionFromAnotherPose) {
  const Corpus& corpus = ExampleCorpus();
  const std::vector<int> clips = testing_support::AllClips(corpus);
  auto variants =
      MakeVariantRigs(corpus, 2, 3, ExampleStats(), 512, testing_support::Encoder(), 2, clips);
  auto again =
      MakeVariantRigs(corpus, 2, 3, ExampleStats(), 512, testing_support::Encoder(), 2, clips);
  ASSERT_TRUE(variants.ok()) << variants.status().message();
  ASSERT_TRUE(again.ok());
  const tokenizer::DataConfig data = testing_support::TinyConfig().data;
  FeatureOptions options;
  options.contact_height = data.contact_height;
  options.contact_speed = data.contact_speed;
  int checked = 0, moved = 0;
  for (int ci : {testing_support::ClipIndex(corpus, "human_bandai_walk.bvh"),
                 testing_support::ClipIndex(corpus, "fox_walk.bvh")}) {
    const CorpusClip& clip = corpus.clips[ci];
    const CorpusRig& base = corpus.rigs[clip.rig];
    const std::vector<VariantRig>& mine = (*variants)[clip.rig];
    ASSERT_EQ(mine.size(), 4u) << "2 shape and 2 reference-pose variants";
    const int T = std::min(32, clip.frames());
    const torch::Tensor windows = clip.features.narrow(0, 0, T).unsqueeze(0);
    for (int i = 0; i < 2; ++i) {
      const VariantRig& shape = mine[i];
      const VariantRig& v = mine[2 + i];
      ASSERT_FALSE(shape.reference.has_value());
      ASSERT_TRUE(v.reference.has_value()) << v.rig.name;
      const Skeleton& s = v.rig.skeleton;
      EXPECT_TRUE(s.Validate().ok()) << v.rig.name;
      EXPECT_EQ(s.names, shape.rig.skeleton.names) << "from shape variant " << i;
      EXPECT_EQ(v.source_of, shape.source_of);
      EXPECT_EQ(v.reference->reference_source, "frame 0") << "its reference is a frame, as unprofiled";
      EXPECT_EQ(v.reference->forward_source, "sides") << v.rig.name;
      EXPECT_NEAR(VerticalRestExtent(s), 1.0, 1e-6) << v.rig.name;
      EXPECT_EQ(v.rig.text.size(), static_cast<size_t>(s.num_joints()) * 512);
      for (int j = 0; j < s.num_joints(); ++j) {
        EXPECT_EQ(s.offsets[j], (*again)[clip.rig][2 + i].rig.skeleton.offsets[j]) << "seeded";
      }
      // the rest pose faces +Z: its left side joints lie toward +X (facing comes from the hips
      // and shoulders; over all pairs, with the arms and legs in a stride, within 25 degrees)
      const WorldMotion rest = RestPoseWorld(s);
      Eigen::Vector3d across = Eigen::Vector3d::Zero();
      for (const auto& [l, r] : FindSidePairs(s)) across += rest.positions[l] - rest.positions[r];
      across.y() = 0;
      EXPECT_GT(across.normalized().x(), 0.9) << v.rig.name;
      auto on_shape = VariantFeatures(base, shape, windows, data.fps, options);
      auto on_variant = VariantFeatures(base, v, windows, data.fps, options);
      ASSERT_TRUE(on_shape.ok() && on_variant.ok()) << on_variant.status().message();
      // the same world motion up to a rotation and the scale: every frame's joint-to-joint
      // distances are the shape variant's divided by the measured height
      const torch::Tensor x = on_variant->narrow(3, kFeatureX, 3)[0];
      const torch::Tensor xs = on_shape->narrow(3, kFeatureX, 3)[0] / v.reference->height;
      const auto distances = [](const torch::Tensor& p) {  // [T, J, 3] -> [T, J, J]
        return (p.unsqueeze(2) - p.unsqueeze(1)).norm(2, 3);
      };
      EXPECT_LT((distances(x) - distances(xs)).abs().max().item<double>(), 1e-4) << v.rig.name;
      // ... from other local rotations where the reference pose left the base's (Bandai's
      // pinned pose is its walk's frame 0, so a variant on that frame keeps nearly the same)
      double away = 0;
      for (int k = 1; k < s.num_joints(); ++k) {
        away = std::max(away, Eigen::AngleAxisd(v.reference->reference.rotations[k]).angle());
      }
      const double rotation_change =
          (on_variant->narrow(3, kFeatureQ, 6) - on_shape->narrow(3, kFeatureQ, 6)).abs().max().item<double>();
      if (away > 0.2) {
        EXPECT_GT(rotation_change, 0.05) << v.rig.name;
        ++moved;
      }
      ++checked;
    }
  }
  EXPECT_EQ(checked, 4);
  EXPECT_GE(moved, 2) << "reference poses away from the base's";
  // no clip of a rig among the pose clips: no reference-pose variants for it
  auto none = MakeVariantRigs(corpus, 1, 3, ExampleStats(), 512, testing_support::Encoder(), 2, {});
  ASSERT_TRUE(none.ok());
  for (const auto& rig : *none) EXPECT_EQ(rig.size(), 1u);
}

TEST(OtherSideConventionTest, ConvertsBothWays) {
  EXPECT_EQ(OtherSideConvention("Hand_L"), "LeftHand");
  EXPECT_EQ(OtherSideConvention("Foot_R"), "RightFoot");
  EXPECT_EQ(OtherSideConvention("LeftArm"), "Arm_L");
  EXPECT_EQ(OtherSideConvention("RightUpLeg"), "UpLeg_R");
  EXPECT_EQ(OtherSideConvention("Spine"), "Spine");
  EXPECT_EQ(OtherSideConvention("Left"), "Left");
}

}  // namespace
}  // namespace anyrig::train
