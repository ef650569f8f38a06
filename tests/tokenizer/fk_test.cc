// Differentiable FK against skeleton/'s exact path: on the canonical example clips, the facing-
// frame positions of the output features reproduce the x channels of the input features, and
// the world positions agree with OutputToMotion + ForwardKinematics.
#include "tokenizer/fk.h"

#include <gtest/gtest.h>

#include "skeleton/kinematics.h"
#include "tests/tokenizer/tokenizer_test_util.h"

namespace anyrig::tokenizer {
namespace {

using testing_support::ClipRigTensors;
using testing_support::ExampleClip;
using testing_support::StatsOf;
using testing_support::ToTensor;

const char* const kClips[] = {"human_accad_walk.bvh", "human_bandai_walk.bvh", "human_cmu_walk.bvh",
                              "fox_walk.bvh",         "snake_walk.bvh",        "spider_walk.bvh",
                              "trex_walk.bvh"};

TEST(FkTest, SixDToMatrixGivesRotations) {
  torch::manual_seed(3);
  const torch::Tensor six = torch::randn({4, 250, 6});
  const torch::Tensor r = SixDToMatrix(six);  // [4, 250, 3, 3]
  ASSERT_EQ(r.sizes(), (std::vector<int64_t>{4, 250, 3, 3}));
  const torch::Tensor eye = torch::eye(3).expand({4, 250, 3, 3});
  EXPECT_LT((torch::matmul(r.transpose(-2, -1), r) - eye).abs().max().item<double>(), 1e-5);
  EXPECT_LT((torch::linalg::det(r) - 1).abs().max().item<double>(), 1e-5);
  // The first column is the normalised first 3-vector; the second lies in the plane of both.
  const torch::Tensor a = six.narrow(-1, 0, 3);
  const torch::Tensor c0 = r.select(-1, 0);
  EXPECT_TRUE(torch::allclose(c0, a / a.norm(2, -1, true), 1e-5, 1e-6));
  const torch::Tensor b = six.narrow(-1, 3, 3);
  const torch::Tensor c2 = r.select(-1, 2);
  EXPECT_LT((c2 * b).sum(-1).abs().max().item<double>(), 1e-4);
}

TEST(FkTest, SixDOfARotationGivesItBack) {
  // The layout of skeleton/rotation.h: first two matrix columns, column-major.
  const Eigen::Quaterniond q =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -0.5).normalized()));
  const Eigen::Matrix3d m = q.toRotationMatrix();
  const torch::Tensor six =
      torch::tensor({m(0, 0), m(1, 0), m(2, 0), m(0, 1), m(1, 1), m(2, 1)}, torch::kDouble)
          .to(torch::kFloat);
  const torch::Tensor r = SixDToMatrix(six);
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(r[i][k].item<double>(), m(i, k), 1e-6);
  }
}

TEST(FkTest, FacingPositionsReproduceTheXChannelsOfEveryExampleClip) {
  for (const char* name : kClips) {
    const FeatureClip clip = ExampleClip(name);
    ASSERT_GT(clip.features.num_frames, 1) << name;
    const RigTensors rig = ClipRigTensors(clip, StatsOf({&clip}), 8);
    const torch::Tensor output = ToTensor(DynamicToOutput(clip.features)).unsqueeze(0);
    const torch::Tensor x = ToTensor(clip.features).narrow(-1, kFeatureX, 3);
    const torch::Tensor facing = FacingPositions(output, rig);
    ASSERT_EQ(facing.sizes(), (std::vector<int64_t>{1, clip.features.num_frames,
                                                    clip.rig.skeleton.num_joints(), 3}));
    const double error = (facing.squeeze(0) - x).abs().max().item<double>();
    EXPECT_LT(error, 1e-4) << name << ": " << clip.rig.skeleton.num_joints() << " joints";
  }
}

// World positions [T, J, 3] of the canonical motion OutputToMotion makes from `output`.
torch::Tensor ExactWorldPositions(const Skeleton& skeleton, const OutputFeatures& output) {
  auto motion = OutputToMotion(skeleton, output);
  EXPECT_TRUE(motion.ok()) << motion.status().message();
  const WorldMotion world = ForwardKinematics(skeleton, *motion);
  std::vector<double> p;
  for (const Eigen::Vector3d& v : world.positions) p.insert(p.end(), {v.x(), v.y(), v.z()});
  return torch::tensor(p, torch::kDouble)
      .to(torch::kFloat)
      .view({output.num_frames, output.num_joints, 3});
}

TEST(FkTest, WorldPositionsAgreeWithOutputToMotion) {
  for (const char* name : kClips) {
    const FeatureClip clip = ExampleClip(name);
    const RigTensors rig = ClipRigTensors(clip, StatsOf({&clip}), 8);
    const OutputFeatures out = DynamicToOutput(clip.features);
    const torch::Tensor output = ToTensor(out).unsqueeze(0);
    const torch::Tensor world =
        WorldPositions(FacingPositions(output, rig), output.select(2, 0).narrow(-1, kOutputR, 4));
    const torch::Tensor exact = ExactWorldPositions(clip.rig.skeleton, out);
    // Rig height 1; float32 accumulation of the root's path over the clip.
    EXPECT_LT((world.squeeze(0) - exact).abs().max().item<double>(), 2e-4) << name;
    // The path is not trivial: the captured human walks leave the origin (the creature
    // loops walk in place).
    if (std::string(name).rfind("human", 0) != 0) continue;
    EXPECT_GT(exact.select(1, 0).narrow(-1, 0, 1).abs().max().item<double>() +
                  exact.select(1, 0).narrow(-1, 2, 1).abs().max().item<double>(),
              0.05)
        << name;
  }
}

TEST(FkTest, BatchesOfWindowsStartingAnywhere) {
  const FeatureClip clip = ExampleClip("human_accad_walk.bvh");
  const RigTensors rig = ClipRigTensors(clip, StatsOf({&clip}), 8);
  const torch::Tensor all = ToTensor(DynamicToOutput(clip.features));
  const int64_t T = 32;
  const torch::Tensor batch = torch::stack({all.narrow(0, 0, T), all.narrow(0, 50, T)});
  const torch::Tensor facing = FacingPositions(batch, rig);
  const torch::Tensor x = ToTensor(clip.features).narrow(-1, kFeatureX, 3);
  EXPECT_LT((facing[1] - x.narrow(0, 50, T)).abs().max().item<double>(), 1e-4);
  // A window decodes in place from its own frame 0: same as the exact inverse from there.
  const torch::Tensor world = WorldPositions(facing, batch.select(2, 0).narrow(-1, kOutputR, 4));
  OutputFeatures window;
  const OutputFeatures out = DynamicToOutput(clip.features);
  window.Reset(T, out.num_joints, out.dim, out.fps);
  std::copy(out.at(50, 0), out.at(50 + T, 0), window.values.begin());
  EXPECT_LT((world[1] - ExactWorldPositions(clip.rig.skeleton, window)).abs().max().item<double>(),
            1e-4);
}

TEST(FkTest, GradientsReachRotationsHeightAndCarriedTranslationsOnly) {
  const FeatureClip clip = ExampleClip("human_cmu_walk.bvh");
  const RigTensors rig = ClipRigTensors(clip, StatsOf({&clip}), 8);
  torch::Tensor output = ToTensor(DynamicToOutput(clip.features)).narrow(0, 0, 8).unsqueeze(0);
  output = (output + 0.01 * torch::randn(output.sizes())).requires_grad_(true);
  FacingPositions(output, rig).pow(2).sum().backward();
  const torch::Tensor g = output.grad().abs().sum(std::vector<int64_t>{0, 1});  // [J, 14]
  EXPECT_GT(g.narrow(-1, kOutputQ, 6).sum().item<double>(), 0);
  EXPECT_GT(g[0][kOutputR + 3].item<double>(), 0);  // root height
  // The root's r0..r2 (heading change, ground step) do not move facing-frame positions.
  EXPECT_EQ(g[0].narrow(0, kOutputR, 3).sum().item<double>(), 0);
  for (int j = 1; j < rig.num_joints; ++j) {
    const double t = g[j].narrow(0, kOutputT, 3).sum().item<double>();
    if (rig.animated[j].item<float>() > 0) {
      EXPECT_GT(t, 0) << "joint " << j;
    } else {
      EXPECT_EQ(t, 0) << "joint " << j << ": t is not carried there";
    }
  }
}

TEST(FkTest, WrongShapesAreErrors) {
  const FeatureClip clip = ExampleClip("snake_walk.bvh");
  const RigTensors rig = ClipRigTensors(clip, StatsOf({&clip}), 8);
  EXPECT_THROW(FacingPositions(torch::zeros({1, 4, rig.num_joints + 1, 14}), rig), c10::Error);
  EXPECT_THROW(FacingPositions(torch::zeros({1, 4, rig.num_joints, 26}), rig), c10::Error);
  EXPECT_THROW(FacingPositions(torch::zeros({4, rig.num_joints, 14}), rig), c10::Error);
}

}  // namespace
}  // namespace anyrig::tokenizer
