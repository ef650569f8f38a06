// The SATA network: shapes on rigs of 1 to 100 joints (chains, trees, the example rigs), one
// rig per call with no cross-talk between the windows of a batch, invariance of the latent to
// how the joints are numbered, every ablation switch doing something, and the bottleneck
// variants.
#include "tokenizer/network.h"

#include <gtest/gtest.h>

#include "tests/tokenizer/tokenizer_test_util.h"
#include "tokenizer/model.h"

namespace anyrig::tokenizer {
namespace {

using testing_support::ClipRigTensors;
using testing_support::ExampleClip;
using testing_support::RigShape;
using testing_support::StatsOf;
using testing_support::SyntheticRigTensors;
using testing_support::SyntheticSkeleton;
using testing_support::TinyConfig;
using testing_support::ToTensor;

std::vector<int64_t> Shape(std::initializer_list<int64_t> s) { return s; }

SataNetwork MakeNetwork(const TokenizerConfig& config, uint64_t seed = 0) {
  torch::manual_seed(seed);
  SataNetwork net(config);
  net->eval();
  return net;
}

torch::Tensor RandomFeatures(int64_t B, int64_t T, int64_t J, uint64_t seed = 1) {
  torch::manual_seed(seed);
  return torch::randn({B, T, J, kDynamicFeatureDim});
}

// A rig of thousands of joints makes the spatial scores [frames, heads, J, J] gigabytes; the
// attention then runs in chunks of sequences with the same result as one at a time.
TEST(NetworkTest, AttentionOverManyJointsRunsInChunksWithTheSameResult) {
  torch::manual_seed(0);
  SelfAttention attention(8, 2);
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({30, 1100, 8});  // 2 x 1100^2 x 4 B = 9.7 MB a sequence
  const torch::Tensor all = attention->forward(x);      // -> chunks of 27 sequences
  for (int64_t n : {0, 26, 27, 29}) {
    EXPECT_TRUE(torch::allclose(all[n], attention->forward(x.narrow(0, n, 1))[0], 1e-5, 1e-6)) << n;
  }
}

TEST(NetworkTest, ShapesOnSyntheticRigsOfAnySize) {
  torch::NoGradGuard no_grad;
  const TokenizerConfig config = TinyConfig();
  SataNetwork net = MakeNetwork(config);
  for (int joints : {1, 6, 22, 43, 100}) {
    for (RigShape shape : {RigShape::kChain, RigShape::kTree}) {
      const RigTensors rig = SyntheticRigTensors(SyntheticSkeleton(joints, shape), 512);
      const EncodeResult enc = net->Encode(RandomFeatures(2, 16, joints), rig);
      ASSERT_EQ(enc.latent.sizes(), Shape({2, 4, 16})) << joints;
      EXPECT_FALSE(enc.logvar.defined());
      const torch::Tensor out = net->Decode(enc.latent, rig);
      ASSERT_EQ(out.sizes(), Shape({2, 16, joints, kOutputFeatureDim})) << joints;
      EXPECT_TRUE(torch::isfinite(out).all().item<bool>()) << joints;
    }
  }
}

TEST(NetworkTest, ShapesOnTheExampleRigsWithTheirOwnFeatures) {
  torch::NoGradGuard no_grad;
  const TokenizerConfig config = TinyConfig();
  for (const char* name : {"human_accad_walk.bvh", "human_cmu_walk.bvh", "fox_walk.bvh",
                           "snake_walk.bvh", "spider_walk.bvh", "trex_walk.bvh"}) {
    const FeatureClip clip = ExampleClip(name);
    const FeatureStats stats = StatsOf({&clip});
    TokenizerModel model(config, stats, 0);
    model.network->eval();
    const RigTensors rig = ClipRigTensors(clip, stats, config.model.text_dim);
    const int64_t J = clip.rig.skeleton.num_joints();
    const torch::Tensor raw = ToTensor(clip.features).narrow(0, 0, 16).unsqueeze(0);
    const torch::Tensor input = model.NormalizeInput(raw, rig);
    const EncodeResult enc = model.network->Encode(input, rig);
    ASSERT_EQ(enc.latent.sizes(), Shape({1, 4, 16})) << name;
    const torch::Tensor out = model.network->Decode(enc.latent, rig);
    ASSERT_EQ(out.sizes(), Shape({1, 16, J, 14})) << name;
    EXPECT_TRUE(torch::isfinite(out).all().item<bool>()) << name;
  }
}

TEST(NetworkTest, AnyWindowLengthUpToMaxFrames) {
  torch::NoGradGuard no_grad;
  const TokenizerConfig config = TinyConfig();  // downsample 4, max_frames 64
  SataNetwork net = MakeNetwork(config);
  const RigTensors rig = SyntheticRigTensors(SyntheticSkeleton(6, RigShape::kTree), 512);
  for (int64_t T : {4, 8, 20, 64}) {
    const EncodeResult enc = net->Encode(RandomFeatures(1, T, 6), rig);
    EXPECT_EQ(enc.latent.sizes(), Shape({1, T / 4, 16}));
    EXPECT_EQ(net->Decode(enc.latent, rig).sizes(), Shape({1, T, 6, 14}));
  }
  EXPECT_THROW(net->Encode(RandomFeatures(1, 18, 6), rig), c10::Error);  // not a multiple of 4
  EXPECT_THROW(net->Encode(RandomFeatures(1, 68, 6), rig), c10::Error);  // over max_frames
  EXPECT_THROW(net->Encode(RandomFeatures(1, 16, 7), rig), c10::Error);  // other rig
  EXPECT_THROW(net->Encode(torch::randn({1, 16, 6, 14}), rig), c10::Error);
  EXPECT_THROW(net->Decode(torch::randn({1, 17, 16}), rig), c10::Error);  // 68 frames
  EXPECT_THROW(net->Decode(torch::randn({1, 4, 15}), rig), c10::Error);
}

// Without autograd the network takes faster paths (per-head strided attention on both
// threads, residual sums in place); they compute the same function as the autograd path.
TEST(NetworkTest, InferencePathsEqualTheAutogradPath) {
  SataNetwork net = MakeNetwork(TinyConfig());
  const RigTensors rig = SyntheticRigTensors(SyntheticSkeleton(22, RigShape::kTree), 512);
  const torch::Tensor x = RandomFeatures(2, 16, 22);
  const torch::Tensor with_grad = net->Encode(x, rig).latent;
  ASSERT_TRUE(with_grad.requires_grad());
  const torch::Tensor decoded_with_grad = net->Decode(with_grad, rig);
  const int threads = torch::get_num_threads();
  for (int t : {1, 2}) {
    torch::set_num_threads(t);
    torch::NoGradGuard no_grad;
    const torch::Tensor latent = net->Encode(x, rig).latent;
    EXPECT_TRUE(torch::allclose(latent, with_grad.detach(), 1e-5, 1e-5)) << t << " threads";
    EXPECT_TRUE(torch::allclose(net->Decode(latent, rig), decoded_with_grad.detach(), 1e-5, 1e-5))
        << t << " threads";
    EXPECT_TRUE(torch::allclose(x, RandomFeatures(2, 16, 22))) << "the input was written to";
  }
  torch::set_num_threads(threads);
  SelfAttention attention(16, 4);
  const torch::Tensor y = torch::randn({5, 7, 16});
  const torch::Tensor reference = attention->forward(y).detach();
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::allclose(attention->forward(y), reference, 1e-5, 1e-6));
}

TEST(NetworkTest, WindowsOfABatchDoNotInteract) {
  torch::NoGradGuard no_grad;
  SataNetwork net = MakeNetwork(TinyConfig());
  const RigTensors rig = SyntheticRigTensors(SyntheticSkeleton(22, RigShape::kTree), 512);
  const torch::Tensor x = RandomFeatures(3, 16, 22);
  const torch::Tensor together = net->Encode(x, rig).latent;
  const torch::Tensor decoded = net->Decode(together, rig);
  for (int64_t b = 0; b < 3; ++b) {
    const torch::Tensor alone = net->Encode(x.narrow(0, b, 1), rig).latent;
    EXPECT_TRUE(torch::allclose(alone[0], together[b], 1e-5, 1e-5)) << b;
    EXPECT_TRUE(torch::allclose(net->Decode(alone, rig)[0], decoded[b], 1e-5, 1e-5)) << b;
  }
}

// A rig from a skeleton with the given per-joint static input and text rows.
RigTensors RigFromParts(const Skeleton& s, const torch::Tensor& static_input,
                        const torch::Tensor& text) {
  const StaticFeatures f = ComputeStaticFeatures(s);
  std::vector<double> offsets, input;
  for (int j = 0; j < s.num_joints(); ++j) {
    for (int a = 0; a < 3; ++a) offsets.push_back(s.offsets[j][a]);
    for (int a = 0; a < 6; ++a) input.push_back(static_input[j][a].item<double>());
  }
  const torch::Tensor t = text.contiguous();
  std::vector<float> text_values(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
  return MakeRigTensors(s.parents, offsets, std::vector<bool>(s.num_joints(), false), f.edge_source,
                        f.edge_target, f.edge_features, input, text_values,
                        static_cast<int>(text.size(1)));
}

TEST(NetworkTest, LatentDoesNotDependOnHowJointsAreNumbered) {
  torch::NoGradGuard no_grad;
  SataNetwork net = MakeNetwork(TinyConfig());
  // 0 -> {1, 2}, 1 -> {3, 4}, 2 -> {5, 6}, 4 -> 7; relabelled: joints 4 and 5 swap places,
  // (and 7 follows its parent), a valid parents-first order of the same tree.
  Skeleton a = SyntheticSkeleton(8, RigShape::kTree);
  a.parents = {-1, 0, 0, 1, 1, 2, 2, 4};
  const std::vector<int64_t> perm = {0, 1, 2, 3, 5, 4, 6, 7};  // new joint k = old perm[k]
  Skeleton b = a;
  for (int k = 0; k < 8; ++k) {
    b.names[k] = a.names[perm[k]];
    b.offsets[k] = a.offsets[perm[k]];
    b.channels[k] = a.channels[perm[k]];
  }
  b.parents = {-1, 0, 0, 1, 2, 1, 2, 5};
  for (int k = 1; k < 8; ++k) {
    ASSERT_EQ(b.parents[k] < 0 ? -1 : perm[b.parents[k]], a.parents[perm[k]]) << k;
  }
  torch::manual_seed(2);
  const torch::Tensor static_input = torch::randn({8, 6}), text = torch::randn({8, 512});
  const torch::Tensor index = torch::tensor(perm, torch::kLong);
  const RigTensors rig_a = RigFromParts(a, static_input, text);
  const RigTensors rig_b =
      RigFromParts(b, static_input.index_select(0, index), text.index_select(0, index));
  const torch::Tensor x = RandomFeatures(2, 16, 8);
  const torch::Tensor za = net->Encode(x, rig_a).latent;
  const torch::Tensor zb = net->Encode(x.index_select(2, index), rig_b).latent;
  EXPECT_TRUE(torch::allclose(za, zb, 1e-5, 1e-5)) << (za - zb).abs().max().item<double>();
  const torch::Tensor ya = net->Decode(za, rig_a), yb = net->Decode(za, rig_b);
  EXPECT_TRUE(torch::allclose(ya.index_select(2, index), yb, 1e-5, 1e-5));
  // ... but the skeleton's edges matter: a chain with the same joints encodes differently.
  Skeleton chain = a;
  chain.parents = {-1, 0, 1, 2, 3, 4, 5, 6};
  const torch::Tensor zc = net->Encode(x, RigFromParts(chain, static_input, text)).latent;
  EXPECT_GT((za - zc).abs().max().item<double>(), 1e-4);
}

TEST(NetworkTest, EveryAblationSwitchChangesTheFunction) {
  torch::NoGradGuard no_grad;
  const TokenizerConfig base = TinyConfig();
  const RigTensors rig = SyntheticRigTensors(SyntheticSkeleton(6, RigShape::kTree), 512);
  const torch::Tensor x = RandomFeatures(1, 16, 6);
  SataNetwork full = MakeNetwork(base);
  const torch::Tensor z = full->Encode(x, rig).latent;
  const torch::Tensor y = full->Decode(z, rig);
  for (int which = 0; which < 5; ++which) {
    TokenizerConfig c = base;
    bool* flag[] = {&c.model.spatial_transformer, &c.model.gnn, &c.model.temporal_transformer,
                    &c.model.modulation, &c.model.text};
    *flag[which] = false;
    SataNetwork net = MakeNetwork(c);
    const torch::Tensor zc = net->Encode(x, rig).latent;
    ASSERT_EQ(zc.sizes(), z.sizes()) << which;
    const torch::Tensor yc = net->Decode(zc, rig);
    ASSERT_EQ(yc.sizes(), y.sizes()) << which;
    EXPECT_TRUE(torch::isfinite(yc).all().item<bool>());
    EXPECT_GT((yc - y).abs().max().item<double>(), 1e-5) << "switch " << which << " does nothing";
  }
  // Without text the rig's descriptions do not matter; with text they do.
  TokenizerConfig no_text = base;
  no_text.model.text = false;
  SataNetwork blind = MakeNetwork(no_text);
  RigTensors other_text = rig;
  other_text.text = torch::randn(rig.text.sizes());
  EXPECT_TRUE(torch::equal(blind->Encode(x, rig).latent, blind->Encode(x, other_text).latent));
  EXPECT_FALSE(torch::equal(full->Encode(x, rig).latent, full->Encode(x, other_text).latent));
}

TEST(NetworkTest, DownsamplingFactors) {
  torch::NoGradGuard no_grad;
  const RigTensors rig = SyntheticRigTensors(SyntheticSkeleton(6, RigShape::kChain), 512);
  for (int ds : {1, 2, 4, 8}) {
    TokenizerConfig c = TinyConfig();
    c.bottleneck.downsample = ds;
    c.data.overlap = std::max(ds, 4);  // whole tokens
    ASSERT_TRUE(c.Validate().ok()) << c.Validate().message();
    SataNetwork net = MakeNetwork(c);
    const EncodeResult enc = net->Encode(RandomFeatures(2, 16, 6), rig);
    EXPECT_EQ(enc.latent.sizes(), Shape({2, 16 / ds, 16})) << ds;
    EXPECT_EQ(net->Decode(enc.latent, rig).sizes(), Shape({2, 16, 6, 14})) << ds;
  }
}

TEST(NetworkTest, VaeBottleneck) {
  torch::NoGradGuard no_grad;
  TokenizerConfig c = TinyConfig();
  c.bottleneck.kind = "vae";
  c.bottleneck.vae_dim = 12;
  SataNetwork net = MakeNetwork(c);
  EXPECT_FALSE(net->quantizer());
  EXPECT_EQ(net->latent_width(), 12);
  const RigTensors rig = SyntheticRigTensors(SyntheticSkeleton(43, RigShape::kTree), 512);
  const EncodeResult enc = net->Encode(RandomFeatures(2, 16, 43), rig);
  EXPECT_EQ(enc.latent.sizes(), Shape({2, 4, 12}));
  EXPECT_EQ(enc.logvar.sizes(), Shape({2, 4, 12}));
  EXPECT_EQ(net->Decode(enc.latent, rig).sizes(), Shape({2, 16, 43, 14}));
  // The quantizer's buffers belong to rvq models only.
  for (const auto& b : net->named_buffers()) {
    EXPECT_EQ(b.key().find("quantizer"), std::string::npos) << b.key();
  }
}

TEST(NetworkTest, SameSeedSameWeights) {
  const TokenizerConfig c = TinyConfig();
  SataNetwork a = MakeNetwork(c, 5), b = MakeNetwork(c, 5), d = MakeNetwork(c, 6);
  auto pa = a->named_parameters(), pb = b->named_parameters(), pd = d->named_parameters();
  ASSERT_EQ(pa.size(), pb.size());
  bool any_different = false;
  for (const auto& p : pa) {
    EXPECT_TRUE(torch::equal(p.value(), pb[p.key()])) << p.key();
    if (!torch::equal(p.value(), pd[p.key()])) any_different = true;
  }
  EXPECT_TRUE(any_different);
}

TEST(NetworkTest, FlopsGrowWithFramesJointsAndWidth) {
  const TokenizerConfig tiny = TinyConfig();
  TokenizerConfig wide = tiny;
  wide.model.width = 32;
  const double base = ForwardFlopsPerWindow(tiny, 64, 24);
  EXPECT_GT(base, 0);
  EXPECT_GT(ForwardFlopsPerWindow(tiny, 64, 48), base);
  EXPECT_GT(ForwardFlopsPerWindow(tiny, 128, 24), base);
  EXPECT_GT(ForwardFlopsPerWindow(wide, 64, 24), 2 * base);
  // Most of the work is per joint-frame: twice the joints, nearly twice the FLOPs.
  EXPECT_NEAR(ForwardFlopsPerWindow(tiny, 64, 48) / base, 2.0, 0.3);
}

// Regression test of a fixed bug (tokenizer/network.cc, PositionTable; tokenizer/config.cc, Validate): an odd width that
// the heads divide (9 with 3 heads) validates, but the sinusoid table has 2 * ceil(width / 2)
// columns, so the temporal block throws a shape error at the first forward.
TEST(NetworkTest, EveryConfigThatValidatesRuns) {
  TokenizerConfig c = TinyConfig();
  c.model.width = 9;
  c.model.heads = 3;
  if (!c.Validate().ok()) return;  // rejecting such widths is a fix too
  torch::NoGradGuard no_grad;
  SataNetwork net = MakeNetwork(c);
  const RigTensors rig = SyntheticRigTensors(SyntheticSkeleton(6, RigShape::kTree), 512);
  EXPECT_NO_THROW({
    const EncodeResult enc = net->Encode(RandomFeatures(1, 16, 6), rig);
    net->Decode(enc.latent, rig);
  });
}

}  // namespace
}  // namespace anyrig::tokenizer
