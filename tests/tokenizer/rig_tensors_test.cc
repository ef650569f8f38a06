// RigTensors: the FK level tables, masks and edge tensors built from a rig's arrays.
#include "tokenizer/rig_tensors.h"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/tokenizer/tokenizer_test_util.h"

namespace anyrig::tokenizer {
namespace {

using testing_support::RigShape;
using testing_support::SyntheticRigTensors;
using testing_support::SyntheticSkeleton;

// Every joint sits once in the levels, right after its parent's level, and the slot tables
// point at its parent; joint_order inverts the concatenation.
void ExpectConsistentLevels(const RigTensors& rig) {
  const int J = rig.num_joints;
  ASSERT_EQ(rig.level_joints.size(), rig.level_parent_slot.size());
  std::vector<int64_t> flat;
  for (size_t l = 0; l < rig.level_joints.size(); ++l) {
    const torch::Tensor joints = rig.level_joints[l];
    const torch::Tensor slots = rig.level_parent_slot[l];
    ASSERT_GT(joints.numel(), 0) << "empty level " << l;
    EXPECT_EQ(slots.numel(), l == 0 ? 0 : joints.numel());
    for (int64_t k = 0; k < joints.numel(); ++k) {
      const int64_t j = joints[k].item<int64_t>();
      flat.push_back(j);
      if (l == 0) {
        EXPECT_EQ(rig.parents[j], -1);
        continue;
      }
      const int64_t parent = rig.level_joints[l - 1][slots[k].item<int64_t>()].item<int64_t>();
      EXPECT_EQ(parent, rig.parents[j]) << "joint " << j;
    }
  }
  ASSERT_EQ(static_cast<int>(flat.size()), J);
  ASSERT_EQ(rig.joint_order.numel(), J);
  for (int j = 0; j < J; ++j) EXPECT_EQ(flat[rig.joint_order[j].item<int64_t>()], j);
}

TEST(RigTensorsTest, LevelsOfChainsAndTrees) {
  for (int joints : {1, 2, 6, 43, 100}) {
    for (RigShape shape : {RigShape::kChain, RigShape::kTree}) {
      const Skeleton s = SyntheticSkeleton(joints, shape);
      const RigTensors rig = SyntheticRigTensors(s, 8);
      EXPECT_EQ(rig.num_joints, joints);
      ExpectConsistentLevels(rig);
      // A chain has one joint per level; a binary tree of J joints has floor(log2 J) + 1.
      const size_t levels =
          shape == RigShape::kChain ? joints : static_cast<size_t>(std::log2(joints)) + 1;
      EXPECT_EQ(rig.level_joints.size(), levels) << joints;
      EXPECT_EQ(rig.edge_source.numel(), 2 * (joints - 1));
      EXPECT_EQ(rig.edge_features.sizes(), (std::vector<int64_t>{2 * (joints - 1), 2}));
      EXPECT_EQ(rig.static_input.sizes(), (std::vector<int64_t>{joints, 6}));
      EXPECT_EQ(rig.text.sizes(), (std::vector<int64_t>{joints, 8}));
      EXPECT_EQ(rig.offsets.sizes(), (std::vector<int64_t>{joints, 3}));
    }
  }
}

TEST(RigTensorsTest, IndexOrderThatIsNotDepthOrder) {
  // 0 -> 1 -> 3, 0 -> 2 -> 4 -> 5, 1 -> 6: depths 0 1 1 2 2 3 2
  const std::vector<int> parents = {-1, 0, 0, 1, 2, 4, 1};
  const int J = 7;
  const RigTensors rig =
      MakeRigTensors(parents, std::vector<double>(J * 3, 0.1), std::vector<bool>(J, false), {}, {},
                     {}, std::vector<double>(J * 6, 0.0), std::vector<float>(J * 4, 0.f), 4);
  ExpectConsistentLevels(rig);
  ASSERT_EQ(rig.level_joints.size(), 4u);
  EXPECT_EQ(rig.level_joints[2].numel(), 3);  // 3, 4, 6
}

TEST(RigTensorsTest, MasksKeepTheRootOutOfT) {
  const std::vector<int> parents = {-1, 0, 1};
  const RigTensors rig =
      MakeRigTensors(parents, {0, 1, 0, 0, 0.5, 0, 0, 0.5, 0}, {true, false, true}, {0, 1, 1, 2},
                     {1, 0, 2, 1}, {1, 0.5, 1, 0.5, 2, 1.0 / 3, 2, 1.0 / 3},
                     std::vector<double>(18, 0.25), std::vector<float>(3 * 2, 1.f), 2);
  // A root flagged as animated still carries no t: its translation is r.
  EXPECT_TRUE(torch::equal(rig.animated, torch::tensor({0.f, 0.f, 1.f})));
  EXPECT_TRUE(torch::equal(rig.root_mask, torch::tensor({1.f, 0.f, 0.f})));
  EXPECT_EQ(rig.edge_source.scalar_type(), torch::kLong);
  EXPECT_TRUE(torch::equal(rig.edge_target, torch::tensor({1, 0, 2, 1}, torch::kLong)));
  EXPECT_FLOAT_EQ(rig.edge_features[2][1].item<float>(), 1.0f / 3);
  EXPECT_FLOAT_EQ(rig.offsets[1][1].item<float>(), 0.5f);
}

TEST(RigTensorsTest, OneJointHasNoEdges) {
  const RigTensors rig = SyntheticRigTensors(SyntheticSkeleton(1, RigShape::kChain), 16);
  EXPECT_EQ(rig.num_joints, 1);
  EXPECT_EQ(rig.edge_source.numel(), 0);
  EXPECT_EQ(rig.edge_features.sizes(), (std::vector<int64_t>{0, 2}));
  ASSERT_EQ(rig.level_joints.size(), 1u);
  EXPECT_EQ(rig.joint_order.numel(), 1);
}

TEST(RigTensorsTest, BadArraysAreBugsThatThrow) {
  const std::vector<float> text(2 * 4, 0.f);
  const std::vector<double> offsets(6, 0.0), input(12, 0.0);
  // A parent after its child.
  EXPECT_THROW(MakeRigTensors({-1, 1}, offsets, {false, false}, {}, {}, {}, input, text, 4),
               c10::Error);
  // Two roots.
  EXPECT_THROW(MakeRigTensors({-1, -1}, offsets, {false, false}, {}, {}, {}, input, text, 4),
               c10::Error);
  // Sizes that do not match the joint count.
  EXPECT_THROW(MakeRigTensors({-1, 0}, {0, 0, 0}, {false, false}, {}, {}, {}, input, text, 4),
               c10::Error);
  EXPECT_THROW(MakeRigTensors({-1, 0}, offsets, {false}, {}, {}, {}, input, text, 4), c10::Error);
  EXPECT_THROW(MakeRigTensors({-1, 0}, offsets, {false, false}, {}, {}, {}, input, text, 8),
               c10::Error);
  EXPECT_THROW(MakeRigTensors({}, {}, {}, {}, {}, {}, {}, {}, 4), c10::Error);
}

}  // namespace
}  // namespace anyrig::tokenizer
