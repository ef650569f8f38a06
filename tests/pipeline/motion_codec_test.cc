// MotionCodec on BVH files with a tiny model made here (statistics of the example corpus,
// codebooks initialised from its latents, saved and loaded like a real model): token shapes
// for long and short clips, tokens owned by the right window, window blending, decoding onto
// other rigs, the motions it writes, and its errors.
#include "pipeline/motion_codec.h"

#include <gtest/gtest.h>

#include "pipeline/tokens_file.h"
#include "skeleton/bvh.h"
#include "skeleton/resample.h"
#include "tests/train/train_test_util.h"

namespace anyrig::pipeline {
namespace {

using testing_support::Encoder;
using testing_support::ExampleRig;
using testing_support::MakeModelFile;
using testing_support::ScopedTempDir;
using testing_support::TinyConfig;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

std::unique_ptr<MotionCodec> LoadCodec(const std::string& path) {
  auto codec = MotionCodec::Load(path, Encoder());
  EXPECT_TRUE(codec.ok()) << codec.status().message();
  return codec.ok() ? std::move(codec).value() : nullptr;
}

class MotionCodecTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!testing_support::HaveTextEncoder()) return;
    dir_ = new ScopedTempDir();
    MakeModelFile(TinyConfig(), dir_->File("model.h5"));
    codec_ = LoadCodec(dir_->File("model.h5")).release();
  }
  static void TearDownTestSuite() {
    delete codec_;
    delete dir_;
    codec_ = nullptr;
    dir_ = nullptr;
  }
  void SetUp() override {
    if (!testing_support::HaveTextEncoder()) GTEST_SKIP() << "no text encoder weights";
    ASSERT_NE(codec_, nullptr);
  }

  static PreparedClip Clip(const std::string& name) {
    auto clip = codec_->PrepareClip(ExampleRig(name));
    EXPECT_TRUE(clip.ok()) << clip.status().message();
    return clip.ok() ? std::move(clip).value() : PreparedClip{};
  }
  static PreparedRig Rig(const std::string& name) {
    auto rig = codec_->PrepareRig(ExampleRig(name));
    EXPECT_TRUE(rig.ok()) << rig.status().message();
    return rig.ok() ? std::move(rig).value() : PreparedRig{};
  }
  // The first `frames` frames of an example clip at the model's 20 fps.
  static PreparedClip ClipOfFrames(const std::string& name, int frames) {
    auto bvh = ReadBvhFile(ExampleRig(name));
    EXPECT_TRUE(bvh.ok());
    Motion m = ResampleMotion(bvh->motion, 20).value();
    EXPECT_GE(m.num_frames, frames);
    m.num_frames = frames;
    m.rotations.resize(static_cast<size_t>(frames) * m.num_joints);
    m.translations.resize(m.rotations.size());
    auto clip = codec_->PrepareClip(bvh->skeleton, m, name + " (cut)");
    EXPECT_TRUE(clip.ok()) << clip.status().message();
    return clip.ok() ? std::move(clip).value() : PreparedClip{};
  }

  // Normalised input of the clip, the last frame held up to a multiple of 4: [1, Tp, J, 26].
  static torch::Tensor PaddedInput(const PreparedClip& clip) {
    torch::Tensor raw = testing_support::ToTensor(clip.features.features);
    const int64_t T = raw.size(0), Tp = (T + 3) / 4 * 4;
    if (Tp > T) raw = torch::cat({raw, raw.narrow(0, T - 1, 1).expand({Tp - T, -1, -1})});
    return codec_->model().NormalizeInput(raw.unsqueeze(0), clip.target.tensors);
  }
  // Token ids of one window [s, s + length) of the padded input, encoded alone: [length/4, 6].
  static torch::Tensor WindowIds(const PreparedClip& clip, int s, int length) {
    torch::NoGradGuard no_grad;
    tokenizer::SataNetwork net = codec_->model().network;  // shares the codec's network
    const auto z = net->Encode(PaddedInput(clip).narrow(1, s, length), clip.target.tensors).latent;
    return net->quantizer()->forward(z.reshape({z.size(1), -1}), 6, false).ids.to(torch::kInt);
  }
  // Raw output of one window decoded alone onto the clip's own rig: [length, J, 14].
  static torch::Tensor WindowOutput(const PreparedClip& clip, int s, int length) {
    torch::NoGradGuard no_grad;
    const auto& model = codec_->model();
    tokenizer::SataNetwork net = model.network;
    const auto z = net->Encode(PaddedInput(clip).narrow(1, s, length), clip.target.tensors).latent;
    const auto q = net->quantizer()->forward(z.reshape({z.size(1), -1}), 6, false);
    const auto y = net->Decode(q.quantized.view(z.sizes()), clip.target.tensors);
    return model.DenormalizeOutput(y, clip.target.tensors).squeeze(0);
  }

  static ScopedTempDir* dir_;
  static MotionCodec* codec_;
};
ScopedTempDir* MotionCodecTest::dir_ = nullptr;
MotionCodec* MotionCodecTest::codec_ = nullptr;

TEST_F(MotionCodecTest, TokensOfLongAndShortClips) {
  // Model frames cover the whole clip: accad: 183 frames at 30 fps (6.07 s) -> 123 at 20 fps
  // (the last at 6.1 s), many windows of 16; the snake: 21 at 24 fps -> 18; the CMU walk: 343 frames at
  // 120 fps (a frame time of 0.008333) -> 58.
  for (const auto& [name, frames] : std::vector<std::pair<std::string, int>>{
           {"human_accad_walk.bvh", 123}, {"snake_walk.bvh", 18}, {"human_cmu_walk.bvh", 58}}) {
    const PreparedClip clip = Clip(name);
    ASSERT_EQ(clip.features.features.num_frames, frames) << name;
    auto tokens = codec_->Tokenize(clip);
    ASSERT_TRUE(tokens.ok()) << tokens.status().message();
    EXPECT_EQ(tokens->scalar_type(), torch::kInt);
    EXPECT_EQ(tokens->sizes(), (std::vector<int64_t>{(frames + 3) / 4, 6})) << name;
    EXPECT_GE(tokens->min().item<int>(), 0);
    EXPECT_LT(tokens->max().item<int>(), 32);
    // Tokens vary along the clip (the codebooks were initialised on data).
    EXPECT_GT(std::get<0>(at::_unique(tokens->select(1, 0))).numel(), 1) << name;
  }
  const PreparedClip two = ClipOfFrames("fox_walk.bvh", 2);
  auto tokens = codec_->Tokenize(two);
  ASSERT_TRUE(tokens.ok()) << tokens.status().message();
  EXPECT_EQ(tokens->sizes(), (std::vector<int64_t>{1, 6}));
}

TEST_F(MotionCodecTest, AClipAboveTheMemoryBoundIsAClearErrorThatSaysWhatFits) {
  // the bound itself: a million frames of a 22-joint rig at 30 fps (peak measured 11.6 GB)
  EXPECT_GT(ClipBytes(1000000, 22, 30, 20), 9e9);
  EXPECT_LT(ClipBytes(100000, 22, 30, 20), 1.5e9);  // measured peak of 100k frames: 1.37 GB
  EXPECT_DOUBLE_EQ(MaxClipBytes(), 4e9);
  auto bvh = ReadBvhFile(ExampleRig("human_accad_walk.bvh"));
  ASSERT_TRUE(bvh.ok());
  setenv("ANYRIG_MAX_CLIP_GB", "0.2", 1);
  EXPECT_DOUBLE_EQ(MaxClipBytes(), 0.2e9);
  Motion long_motion = bvh->motion;  // 183 frames, claimed as 200k (the check comes first)
  long_motion.num_frames = 200000;
  auto refused = codec_->PrepareClip(bvh->skeleton, long_motion, "long.bvh");
  unsetenv("ANYRIG_MAX_CLIP_GB");
  ASSERT_FALSE(refused.ok());
  const std::string m = refused.status().message();
  EXPECT_NE(m.find("long.bvh: 200000 frames x 22 joints would take about"), std::string::npos) << m;
  EXPECT_NE(m.find("split it into clips of at most"), std::string::npos) << m;
  EXPECT_TRUE(codec_->PrepareClip(bvh->skeleton, bvh->motion, "walk.bvh").ok());
}

TEST_F(MotionCodecTest, EachTokenComesFromTheWindowThatOwnsIt) {
  const PreparedClip clip = Clip("human_accad_walk.bvh");  // 123 frames, padded to 124
  const torch::Tensor tokens = codec_->Tokenize(clip).value();
  // Windows of 16 frames start every 12 (0, 12, ..., 96) and the last at 108. Each owns
  // the tokens up to halfway into its overlaps (rounded down to the token grid): window 0
  // owns frames [0, 12), window 48 owns [48, 60), the last window [108, 124).
  const torch::Tensor first = WindowIds(clip, 0, 16);
  EXPECT_TRUE(torch::equal(tokens.narrow(0, 0, 3), first.narrow(0, 0, 3)));
  const torch::Tensor middle = WindowIds(clip, 48, 16);
  EXPECT_TRUE(torch::equal(tokens.narrow(0, 12, 3), middle.narrow(0, 0, 3)));
  const torch::Tensor last = WindowIds(clip, 108, 16);
  EXPECT_TRUE(torch::equal(tokens.narrow(0, 27, 4), last));
  // A window's tokens depend on their context: the ids of window 12 differ from window 0's
  // at the same frames somewhere in the clip, or ownership would not matter.
  bool context_matters = false;
  for (int s = 12; s <= 96 && !context_matters; s += 12) {
    context_matters = !torch::equal(WindowIds(clip, s, 16).narrow(0, 0, 1),
                                    WindowIds(clip, s - 12, 16).narrow(0, 3, 1));
  }
  EXPECT_TRUE(context_matters);
}

TEST_F(MotionCodecTest, AClipOfOneWindowDecodesLikeItsReconstruction) {
  const PreparedClip clip = ClipOfFrames("human_bandai_walk.bvh", 16);
  const torch::Tensor tokens = codec_->Tokenize(clip).value();
  ASSERT_EQ(tokens.sizes(), (std::vector<int64_t>{4, 6}));
  EXPECT_TRUE(torch::equal(tokens, WindowIds(clip, 0, 16)));
  auto decoded = codec_->DecodeTokens(tokens, clip.target);
  ASSERT_TRUE(decoded.ok()) << decoded.status().message();
  const int64_t J = clip.target.tensors.num_joints;
  EXPECT_EQ(decoded->sizes(), (std::vector<int64_t>{16, J, 14}));
  const torch::Tensor reconstructed = codec_->ReconstructFeatures(clip, clip.target);
  EXPECT_TRUE(torch::allclose(*decoded, reconstructed, 1e-4, 1e-5))
      << (*decoded - reconstructed).abs().max().item<double>();
  EXPECT_TRUE(torch::allclose(reconstructed, WindowOutput(clip, 0, 16), 1e-5, 1e-6));
}

TEST_F(MotionCodecTest, ReconstructionBlendsOverlappingWindows) {
  const PreparedClip clip = Clip("human_accad_walk.bvh");
  const torch::Tensor out = codec_->ReconstructFeatures(clip, clip.target);
  const int64_t J = clip.target.tensors.num_joints;
  ASSERT_EQ(out.sizes(), (std::vector<int64_t>{123, J, 14}));
  EXPECT_TRUE(torch::isfinite(out).all().item<bool>());
  const torch::Tensor w0 = WindowOutput(clip, 0, 16), w1 = WindowOutput(clip, 12, 16);
  // Frames only window 0 covers are its output.
  EXPECT_TRUE(torch::allclose(out.narrow(0, 0, 12), w0.narrow(0, 0, 12), 1e-5, 1e-6));
  // In the overlap [12, 16) each value lies between the two windows' values (a cross-fade).
  const torch::Tensor a = w0.narrow(0, 12, 4), b = w1.narrow(0, 0, 4), o = out.narrow(0, 12, 4);
  const torch::Tensor lo = torch::min(a, b) - 1e-5, hi = torch::max(a, b) + 1e-5;
  EXPECT_TRUE(((o >= lo) & (o <= hi)).all().item<bool>());
  EXPECT_GT((o - a).abs().max().item<double>(), 1e-6);  // both windows contribute
  EXPECT_GT((o - b).abs().max().item<double>(), 1e-6);
  // Frames only window 1 covers, [16, 24), are its output.
  EXPECT_TRUE(torch::allclose(out.narrow(0, 16, 8), w1.narrow(0, 4, 8), 1e-5, 1e-6));
  // The end comes from the last window [108, 124), cut back to the clip's 123 frames.
  const torch::Tensor wl = WindowOutput(clip, 108, 16);
  EXPECT_TRUE(torch::allclose(out.narrow(0, 112, 10), wl.narrow(0, 4, 10), 1e-5, 1e-6));
  // Decoding the clip's tokens covers every padded frame.
  auto decoded = codec_->DecodeTokens(codec_->Tokenize(clip).value(), clip.target);
  ASSERT_TRUE(decoded.ok()) << decoded.status().message();
  EXPECT_EQ(decoded->sizes(), (std::vector<int64_t>{124, J, 14}));
}

TEST_F(MotionCodecTest, TokensDecodeOntoAnyRig) {
  const PreparedClip clip = Clip("human_cmu_walk.bvh");
  const torch::Tensor tokens = codec_->Tokenize(clip).value();  // [15, 6]
  for (const char* rig_name :
       {"fox_walk.bvh", "spider_walk.bvh", "snake_walk.bvh", "human_accad_walk.bvh"}) {
    const PreparedRig rig = Rig(rig_name);
    auto out = codec_->DecodeTokens(tokens, rig);
    ASSERT_TRUE(out.ok()) << out.status().message();
    const int64_t J = rig.canonical.skeleton.num_joints();
    ASSERT_EQ(out->sizes(), (std::vector<int64_t>{60, J, 14})) << rig_name;
    EXPECT_TRUE(torch::isfinite(*out).all().item<bool>());
    // r only at the root, t only where the rig carries it.
    EXPECT_EQ(out->narrow(1, 1, J - 1).narrow(-1, kOutputR, 4).abs().max().item<float>(), 0);
    for (int j = 0; j < J; ++j) {
      if (rig.tensors.animated[j].item<float>() == 0) {
        EXPECT_EQ(out->select(1, j).narrow(-1, kOutputT, 3).abs().max().item<float>(), 0);
      }
    }
  }
}

// Every value of a motion is finite.
bool Finite(const Motion& m) {
  for (const auto& q : m.rotations) {
    if (!q.coeffs().allFinite()) return false;
  }
  for (const auto& t : m.translations) {
    if (!t.allFinite()) return false;
  }
  return true;
}

TEST_F(MotionCodecTest, ReconstructRetargetAndDetokenizeGiveMotionsOnTheTargetRig) {
  auto source = ReadBvhFile(ExampleRig("human_accad_walk.bvh"));
  auto fox = ReadBvhFile(ExampleRig("fox_walk.bvh"));
  auto spider = ReadBvhFile(ExampleRig("spider_walk.bvh"));
  ASSERT_TRUE(source.ok() && fox.ok() && spider.ok());
  const PreparedClip clip = Clip("human_accad_walk.bvh");

  auto reconstructed = codec_->Reconstruct(clip);
  ASSERT_TRUE(reconstructed.ok()) << reconstructed.status().message();
  EXPECT_EQ(reconstructed->num_joints, source->skeleton.num_joints());
  EXPECT_DOUBLE_EQ(reconstructed->fps, source->motion.fps);
  EXPECT_EQ(reconstructed->num_frames, source->motion.num_frames);
  EXPECT_TRUE(Finite(*reconstructed));
  EXPECT_FALSE(WriteBvhString(source->skeleton, *reconstructed).empty());

  const PreparedRig fox_rig = Rig("fox_walk.bvh");
  auto retargeted = codec_->Retarget(clip, fox_rig);
  ASSERT_TRUE(retargeted.ok()) << retargeted.status().message();
  EXPECT_EQ(retargeted->num_joints, fox->skeleton.num_joints());
  EXPECT_DOUBLE_EQ(retargeted->fps, source->motion.fps);
  EXPECT_EQ(retargeted->num_frames, source->motion.num_frames);
  EXPECT_TRUE(Finite(*retargeted));

  const torch::Tensor tokens = codec_->Tokenize(clip).value();
  const PreparedRig spider_rig = Rig("spider_walk.bvh");
  auto detokenized =
      codec_->Detokenize(tokens, spider_rig, 24.0, clip.features.features.num_frames);
  ASSERT_TRUE(detokenized.ok()) << detokenized.status().message();
  EXPECT_EQ(detokenized->num_joints, spider->skeleton.num_joints());
  EXPECT_DOUBLE_EQ(detokenized->fps, 24.0);
  // 123 frames at 20 fps span 6.1 s: 147 frames at 24 fps.
  EXPECT_EQ(detokenized->num_frames, 147);
  EXPECT_TRUE(Finite(*detokenized));
  // Without model_frames every decoded frame is kept (124 at 20 fps).
  auto all = codec_->Detokenize(tokens, spider_rig, 20.0);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->num_frames, 124);
}

TEST_F(MotionCodecTest, OutputsKeepTheFrameCountAndRateAskedFor) {
  // The ACCAD walk at the rates users bring (24, 30, 100, 120 fps) and lengths that do not
  // fall on the model's 20 fps grid: every output has the input's frames, or those asked for.
  auto accad = ReadBvhFile(ExampleRig("human_accad_walk.bvh"));
  ASSERT_TRUE(accad.ok());
  const PreparedRig fox_rig = Rig("fox_walk.bvh");
  for (const double fps : {24.0, 30.0, 100.0, 120.0}) {
    for (const int frames : {20, 77, 121}) {
      SCOPED_TRACE(std::to_string(fps) + " fps, " + std::to_string(frames) + " frames");
      auto at = ResampleMotion(accad->motion, fps, frames);
      ASSERT_TRUE(at.ok());
      auto clip = codec_->PrepareClip(accad->skeleton, *at, "walk");
      ASSERT_TRUE(clip.ok()) << clip.status().message();
      auto reconstructed = codec_->Reconstruct(*clip);
      ASSERT_TRUE(reconstructed.ok()) << reconstructed.status().message();
      EXPECT_EQ(reconstructed->num_frames, frames);
      EXPECT_DOUBLE_EQ(reconstructed->fps, fps);
      auto retargeted = codec_->Retarget(*clip, fox_rig);
      ASSERT_TRUE(retargeted.ok()) << retargeted.status().message();
      EXPECT_EQ(retargeted->num_frames, frames);
      EXPECT_DOUBLE_EQ(retargeted->fps, fps);
      const torch::Tensor tokens = codec_->Tokenize(*clip).value();
      auto detokenized = codec_->Detokenize(tokens, fox_rig, fps,
                                            clip->features.features.num_frames, frames);
      ASSERT_TRUE(detokenized.ok()) << detokenized.status().message();
      EXPECT_EQ(detokenized->num_frames, frames);
      EXPECT_DOUBLE_EQ(detokenized->fps, fps);
    }
  }
}

TEST_F(MotionCodecTest, TargetRigsNeedNoMotion) {
  ScopedTempDir dir;
  auto fox = ReadBvhFile(ExampleRig("fox_walk.bvh"));
  ASSERT_TRUE(fox.ok());
  Motion none = fox->motion;
  none.num_frames = 0;
  none.rotations.clear();
  none.translations.clear();
  const std::string path = dir.File("fox_rig.bvh");
  ASSERT_TRUE(WriteBvhFile(path, fox->skeleton, none).ok());
  auto rig = codec_->PrepareRig(path);
  ASSERT_TRUE(rig.ok()) << rig.status().message();
  auto motion = codec_->Detokenize(torch::zeros({4, 6}, torch::kInt), *rig, 30.0);
  ASSERT_TRUE(motion.ok()) << motion.status().message();
  EXPECT_EQ(motion->num_joints, fox->skeleton.num_joints());
  // ... but a clip to encode needs two frames or more.
  auto empty = codec_->PrepareClip(path);
  ASSERT_FALSE(empty.ok());
  EXPECT_TRUE(Contains(empty.status().message(), path)) << empty.status().message();
  EXPECT_TRUE(Contains(empty.status().message(), "at least 2")) << empty.status().message();
  Motion one = fox->motion;
  one.num_frames = 1;
  one.rotations.resize(one.num_joints);
  one.translations.resize(one.num_joints);
  auto single = codec_->PrepareClip(fox->skeleton, one, "one.bvh");
  ASSERT_FALSE(single.ok());
  EXPECT_TRUE(Contains(single.status().message(), "one.bvh: 1 frame(s)"))
      << single.status().message();
  auto missing = codec_->PrepareRig(dir.File("none.bvh"));
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(Contains(missing.status().message(), dir.File("none.bvh")));
}

// The direction a root with `heading` faces, and a ground point, in the world of `rig`'s file.
Eigen::Vector3d WorldFacing(const CanonicalRig& rig, double heading) {
  return rig.source_to_canonical.transpose() *
         Eigen::Vector3d(std::sin(heading), 0, std::cos(heading));
}
Eigen::Vector3d WorldGround(const CanonicalRig& rig, const Eigen::Vector2d& xz) {
  return rig.source_to_canonical.transpose() * Eigen::Vector3d(xz.x(), 0, xz.y());
}

// A copy of the clip's rig whose reference pose, motion and profile axes are turned by `turn`
// at the root: about the up axis, the character referenced to a pose that faces another way
// (as an unprofiled rig referenced to its frame 0 may); about X, the scene exported Z-up.
PreparedRig TurnedRig(const MotionCodec& codec, const PreparedClip& clip,
                      const Eigen::Quaterniond& turn) {
  Pose pose = clip.target.canonical.reference;
  pose.rotations[0] = turn * pose.rotations[0];
  pose.translations[0] = turn * pose.translations[0];
  Motion motion = clip.source_motion;
  for (int t = 0; t < motion.num_frames; ++t) {
    motion.rotation(t, 0) = turn * motion.rotation(t, 0);
    motion.translation(t, 0) = turn * motion.translation(t, 0);
  }
  RigProfile profile = codec.ProfileFor(clip.target.source);
  if (profile.up) profile.up = turn * *profile.up;
  if (profile.forward) profile.forward = turn * *profile.forward;
  profile.reference_pose = PinPose(clip.target.source, pose, EulerOrder{2, 0, 1}, "turned");
  auto rig = codec.PrepareRig(clip.target.source, motion, "turned", "", profile);
  EXPECT_TRUE(rig.ok()) << rig.status().message();
  return rig.ok() ? std::move(rig).value() : PreparedRig{};
}

TEST_F(MotionCodecTest, RetargetedMotionStartsFacingTheSourcesWayInTheWorld) {
  const PreparedClip clip = Clip("human_accad_walk.bvh");
  const CanonicalRig& from = clip.target.canonical;
  const RootStart source = MotionRootStart(clip.features.canonical, 0);
  // Onto its own rig: the start as reconstruction has it.
  const RootStart own = RetargetStart(clip, clip.target);
  EXPECT_NEAR(own.heading, source.heading, 1e-9);
  EXPECT_NEAR((own.ground_xz - source.ground_xz).norm(), 0, 1e-9);

  // Onto the rig turned 90 degrees about its up axis: the canonical frames differ by the turn,
  // the start faces the same way and stands on the same spot of the shared world.
  const Eigen::Quaterniond quarter(Eigen::AngleAxisd(M_PI / 2, from.up));
  const PreparedRig turned = TurnedRig(*codec_, clip, quarter);
  const CanonicalRig& to = turned.canonical;
  ASSERT_NEAR(std::abs(to.forward.dot(from.forward)), 0, 0.1) << "the test rig did not turn";
  const RootStart start = RetargetStart(clip, turned);
  EXPECT_NEAR((WorldFacing(to, start.heading) - WorldFacing(from, source.heading)).norm(), 0, 1e-6);
  EXPECT_NEAR(
      (WorldGround(to, start.ground_xz) - WorldGround(from, source.ground_xz)).norm(), 0, 1e-6);

  // Onto a copy exported Z-up (the source is Y-up): the worlds meet by the shortest arc from Y
  // to Z, a quarter turn about X.
  ASSERT_NEAR(from.up.y(), 1, 1e-6);
  const Eigen::Quaterniond z_up(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
  const PreparedRig lying = TurnedRig(*codec_, clip, z_up);
  ASSERT_NEAR(lying.canonical.up.z(), 1, 1e-3) << "the test rig is not Z-up";
  const RootStart upright = RetargetStart(clip, lying);
  EXPECT_NEAR((WorldFacing(lying.canonical, upright.heading) -
               z_up * WorldFacing(from, source.heading)).norm(), 0, 1e-3);

  // Both copies have the clip's canonical rig, so the decoder gives them the motion it gives the
  // clip's own rig. The turned copy shares the source's world: the same motion lands in its
  // file, facing the same way. The Z-up copy's world is the source's turned by z_up.
  auto own_motion = codec_->Retarget(clip, clip.target);
  ASSERT_TRUE(own_motion.ok()) << own_motion.status().message();
  for (const auto& [rig, turn] :
       {std::pair{&turned, Eigen::Quaterniond::Identity()}, std::pair{&lying, z_up}}) {
    SCOPED_TRACE(rig == &turned ? "turned about up" : "Z-up");
    auto motion = codec_->Retarget(clip, *rig);
    ASSERT_TRUE(motion.ok()) << motion.status().message();
    ASSERT_EQ(motion->num_frames, own_motion->num_frames);
    double rotation_error = 0, position_error = 0;
    for (int t = 0; t < motion->num_frames; ++t) {
      const Eigen::Quaterniond expected = turn * own_motion->rotation(t, 0);
      rotation_error = std::max(rotation_error, 1 - std::abs(motion->rotation(t, 0).dot(expected)));
      position_error = std::max(
          position_error, (motion->translation(t, 0) - turn * own_motion->translation(t, 0)).norm());
    }
    EXPECT_LT(rotation_error, 1e-6);
    EXPECT_LT(position_error, 1e-3 * from.height);
  }
}

TEST_F(MotionCodecTest, BadTokensAreErrors) {
  const PreparedRig rig = Rig("snake_walk.bvh");
  const torch::Tensor good = torch::zeros({5, 6}, torch::kInt);
  ASSERT_TRUE(codec_->DecodeTokens(good, rig).ok());
  torch::Tensor high = good.clone();
  high[2][4] = 32;
  auto h = codec_->DecodeTokens(high, rig);
  ASSERT_FALSE(h.ok());
  EXPECT_TRUE(Contains(h.status().message(), "out of range: found 0..32")) << h.status().message();
  EXPECT_TRUE(Contains(h.status().message(), "32 codes per layer")) << h.status().message();
  torch::Tensor low = good.clone();
  low[0][0] = -1;
  EXPECT_FALSE(codec_->DecodeTokens(low, rig).ok());
  EXPECT_FALSE(codec_->DecodeTokens(torch::zeros({5, 5}, torch::kInt), rig).ok());
  EXPECT_FALSE(codec_->DecodeTokens(torch::zeros({30}, torch::kInt), rig).ok());
  EXPECT_FALSE(codec_->DecodeTokens(torch::zeros({0, 6}, torch::kInt), rig).ok());
  EXPECT_FALSE(codec_->Detokenize(high, rig, 30).ok());
  // Out-of-range ids that come from a tokens file: refused when the file is read.
  ScopedTempDir dir;
  TokensFile file;
  file.model_hash = codec_->model_hash();
  file.layers = 6;
  file.codebook_size = 32;
  file.downsample = 4;
  file.model_fps = 20;
  TokenClip c;
  c.name = "bad";
  c.source = "bad.bvh";
  c.fps = 30;
  c.frames = 30;
  c.model_frames = 20;
  c.rig_hash = rig.hash;
  c.tokens = torch::full({5, 6}, 40, torch::kInt);
  file.clips.push_back(c);
  ASSERT_TRUE(WriteTokensFile(dir.File("bad.h5"), file).ok());
  auto read = ReadTokensFile(dir.File("bad.h5"));
  ASSERT_FALSE(read.ok());
  EXPECT_TRUE(Contains(read.status().message(),
                       "clip 'bad': token 40 at row 0, layer 0 is outside the codebook of 32 codes"))
      << read.status().message();
}

TEST_F(MotionCodecTest, LoadErrorsAndVaeModels) {
  ScopedTempDir dir;
  auto missing = MotionCodec::Load(dir.File("none.h5"), Encoder());
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(Contains(missing.status().message(), dir.File("none.h5")));
  tokenizer::TokenizerConfig vae = TinyConfig();
  vae.bottleneck.kind = "vae";
  MakeModelFile(vae, dir.File("vae.h5"));
  auto codec = LoadCodec(dir.File("vae.h5"));
  ASSERT_TRUE(codec);
  auto clip = codec->PrepareClip(ExampleRig("snake_walk.bvh"));
  ASSERT_TRUE(clip.ok());
  auto tokens = codec->Tokenize(*clip);
  ASSERT_FALSE(tokens.ok());
  EXPECT_TRUE(Contains(tokens.status().message(), "VAE")) << tokens.status().message();
  EXPECT_FALSE(codec->DecodeTokens(torch::zeros({4, 6}, torch::kInt), clip->target).ok());
  auto reconstructed = codec->Reconstruct(*clip);  // no tokens needed
  ASSERT_TRUE(reconstructed.ok()) << reconstructed.status().message();
  EXPECT_TRUE(Finite(*reconstructed));
  // Other models, other hashes; the hash is the model's.
  EXPECT_NE(codec->model_hash(), codec_->model_hash());
  EXPECT_EQ(codec_->model_hash(), codec_->model().Hash());
}

// BUG (see ConfigTest.OverlapMustBeAMultipleOfDownsample): with data.overlap 6 and
// downsample 4, MotionCodec::Windows starts a window at frame 10, and Tokenize stores that
// window's token for frames [10, 14) as the token of frames [12, 16). Every token must be what
// some window aligned to the token grid gives for its frames.
TEST_F(MotionCodecTest, DISABLED_TokensOfMisalignedWindowsMatchTheirFrames) {
  tokenizer::TokenizerConfig config = TinyConfig();
  config.data.overlap = 6;
  if (!config.Validate().ok()) return;  // rejecting the config is a fix too
  ScopedTempDir dir;
  MakeModelFile(config, dir.File("model.h5"));
  auto codec = LoadCodec(dir.File("model.h5"));
  ASSERT_TRUE(codec);
  auto bvh = ReadBvhFile(ExampleRig("human_accad_walk.bvh"));
  Motion m = ResampleMotion(bvh->motion, 20).value();
  m.num_frames = 28;
  m.rotations.resize(28 * m.num_joints);
  m.translations.resize(m.rotations.size());
  auto clip = codec->PrepareClip(bvh->skeleton, m, "cut");
  ASSERT_TRUE(clip.ok());
  const torch::Tensor tokens = codec->Tokenize(*clip).value();  // [7, 6]
  torch::NoGradGuard no_grad;
  const auto& model = codec->model();
  const torch::Tensor input = model.NormalizeInput(
      testing_support::ToTensor(clip->features.features).unsqueeze(0), clip->target.tensors);
  tokenizer::SataNetwork net = model.network;
  std::map<int, torch::Tensor> aligned;  // window start -> ids [4, 6]
  for (int s = 0; s <= 12; s += 4) {
    const auto z = net->Encode(input.narrow(1, s, 16), clip->target.tensors).latent;
    aligned[s] = net->quantizer()->forward(z.reshape({4, -1}), 6, false).ids.to(torch::kInt);
  }
  for (int n = 0; n < 7; ++n) {
    bool found = false;
    for (const auto& [s, ids] : aligned) {
      if (4 * n >= s && 4 * n < s + 16 && torch::equal(ids[(4 * n - s) / 4], tokens[n]))
        found = true;
    }
    EXPECT_TRUE(found) << "token " << n << " matches no aligned window";
  }
}

}  // namespace
}  // namespace anyrig::pipeline
