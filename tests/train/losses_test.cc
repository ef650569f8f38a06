// Reconstruction losses: zero where the output is the target, the weights of the config, and
// one backward pass of the loss (plus commitment) reaching every parameter of the network;
// with an ablation switch off, exactly the modules it removes get no gradient.
#include "train/losses.h"

#include <gtest/gtest.h>

#include "tests/train/train_test_util.h"
#include "train/sampler.h"

namespace anyrig::train {
namespace {

using testing_support::AllClips;
using testing_support::CorpusRigTensors;
using testing_support::ExampleCorpus;
using testing_support::ExampleStats;
using testing_support::TinyConfig;

const char* const kTerms[] = {"contact",  "foot_slide", "ground",      "position", "root",
                              "rotation", "smooth",     "translation", "velocity"};

// Windows of the accad walk (22 joints) and of the fox.
struct Windows {
  torch::Tensor raw;
  tokenizer::RigTensors rig;
};
Windows WindowsOf(const std::string& file) {
  const Corpus& corpus = ExampleCorpus();
  const CorpusClip& c = corpus.clips[testing_support::ClipIndex(corpus, file)];
  Windows w;
  w.rig = CorpusRigTensors(corpus, c.rig, ExampleStats());
  w.raw = torch::stack({c.features.narrow(0, 0, 16), c.features.narrow(0, c.frames() - 16, 16)});
  return w;
}

TEST(LossesTest, TheTargetItselfCostsNothing) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const tokenizer::TokenizerModel model(TinyConfig(), ExampleStats(), 0);
  for (const char* file : {"human_accad_walk.bvh", "fox_walk.bvh"}) {
    const Windows w = WindowsOf(file);
    const torch::Tensor input = model.NormalizeInput(w.raw, w.rig);
    const torch::Tensor output = tokenizer::TokenizerModel::TargetFromInput(input);
    const LossTerms terms = ReconstructionLoss(model, w.raw, input, output, w.rig);
    ASSERT_EQ(terms.values.size(), std::size(kTerms));
    for (const char* t : kTerms) ASSERT_TRUE(terms.values.count(t)) << t;
    for (const char* t : {"rotation", "root", "translation", "contact"}) {
      EXPECT_EQ(terms.values.at(t), 0.0) << file << " " << t;
    }
    // FK of the exact output reproduces the positions, so their terms vanish too.
    EXPECT_LT(terms.values.at("position"), 1e-9) << file;
    EXPECT_LT(terms.values.at("velocity"), 1e-6) << file;
    EXPECT_LT(terms.joint_position_error, 1e-4) << file;
    // Sliding, ground and smoothness judge the output itself: a real walk has a little.
    EXPECT_GE(terms.values.at("foot_slide"), 0.0);
    EXPECT_GE(terms.values.at("ground"), 0.0);
    EXPECT_GT(terms.values.at("smooth"), 0.0);
  }
}

TEST(LossesTest, WeightsComeFromTheConfig) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  tokenizer::TokenizerConfig config = TinyConfig();
  const Windows w = WindowsOf("human_accad_walk.bvh");
  torch::manual_seed(0);
  const tokenizer::TokenizerModel a(config, ExampleStats(), 0);
  const torch::Tensor input = a.NormalizeInput(w.raw, w.rig);
  const torch::Tensor output = tokenizer::TokenizerModel::TargetFromInput(input) +
                               0.3 * torch::randn({2, 16, w.rig.num_joints, kOutputFeatureDim});
  const LossTerms base = ReconstructionLoss(a, w.raw, input, output, w.rig);
  double weighted = 0;
  const tokenizer::LossConfig l = config.loss;  // the weights before the change below
  const std::map<std::string, double> weight = {
      {"rotation", l.rotation},     {"root", l.root},         {"translation", l.translation},
      {"contact", l.contact},       {"position", l.position}, {"velocity", l.velocity},
      {"foot_slide", l.foot_slide}, {"ground", l.ground},     {"smooth", l.smooth}};
  const bool carries_t = w.rig.animated.sum().item<float>() > 0;
  for (const auto& [name, v] : base.values) {
    if (name != "translation" || carries_t) {
      EXPECT_GT(v, 0) << name;
    }
    weighted += weight.at(name) * v;
  }
  EXPECT_NEAR(base.total.item<double>(), weighted, 1e-5 * weighted);
  EXPECT_GT(base.joint_position_error, 0.001);
  // Doubling one weight adds that term once more.
  config.loss.position *= 2;
  const tokenizer::TokenizerModel b(config, ExampleStats(), 0);
  const LossTerms doubled = ReconstructionLoss(b, w.raw, input, output, w.rig);
  EXPECT_NEAR(doubled.total.item<double>() - base.total.item<double>(),
              l.position * base.values.at("position"), 1e-4 * weighted);
}

// One training step's loss (reconstruction + commitment) on real windows, backward.
std::map<std::string, torch::Tensor> Gradients(const tokenizer::TokenizerConfig& config,
                                               const std::string& file) {
  tokenizer::TokenizerModel model(config, ExampleStats(), 0);
  model.network->train();
  const Windows w = WindowsOf(file);
  const torch::Tensor input = model.NormalizeInput(w.raw, w.rig);
  const tokenizer::EncodeResult enc = model.network->Encode(input, w.rig);
  const int64_t B = enc.latent.size(0), Tq = enc.latent.size(1), L = enc.latent.size(2);
  auto q = model.network->quantizer()->forward(enc.latent.reshape({B * Tq, L}),
                                               config.bottleneck.layers, true);
  const torch::Tensor output = model.network->Decode(q.quantized.view({B, Tq, L}), w.rig);
  const LossTerms terms = ReconstructionLoss(model, w.raw, input, output, w.rig);
  (terms.total + config.bottleneck.commitment * q.commitment).backward();
  std::map<std::string, torch::Tensor> grads;
  for (const auto& p : model.network->named_parameters()) grads[p.key()] = p.value().grad();
  return grads;
}

// Parameters without a gradient (undefined or all zero).
std::set<std::string> WithoutGradient(const std::map<std::string, torch::Tensor>& grads) {
  std::set<std::string> out;
  for (const auto& [name, g] : grads) {
    if (!g.defined() || g.abs().max().item<double>() == 0 ||
        !torch::isfinite(g).all().item<bool>()) {
      out.insert(name);
    }
  }
  return out;
}

bool HasPart(const std::string& name, const std::vector<std::string>& parts) {
  for (const std::string& p : parts) {
    if (name.find(p) != std::string::npos) return true;
  }
  return false;
}

TEST(LossesTest, TheGradientReachesEveryParameter) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const auto grads = Gradients(TinyConfig(), "human_accad_walk.bvh");
  EXPECT_GT(grads.size(), 50u);
  EXPECT_EQ(WithoutGradient(grads), std::set<std::string>{});
}

TEST(LossesTest, AblationsLeaveExactlyTheirModulesWithoutGradient) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  struct Case {
    const char* what;
    std::function<void(tokenizer::ModelConfig*)> off;
    std::vector<std::string> unused;  // name parts of the parameters that get no gradient
  };
  const std::vector<Case> cases = {
      {"text", [](auto* m) { m->text = false; }, {"modulation.phi_t."}},
      {"modulation",
       [](auto* m) { m->modulation = false; },
       {"modulation.psi.", "modulation.gate.", "modulation.norm."}},
      {"gnn", [](auto* m) { m->gnn = false; }, {"gine_mlp.", "gine_eps", ".edge."}},
      {"spatial transformer",
       [](auto* m) { m->spatial_transformer = false; },
       {"spatial_attention."}},
      // norm2 normalises only the temporal attention's input
      {"temporal transformer",
       [](auto* m) { m->temporal_transformer = false; },
       {"temporal_attention.", ".norm2."}},
  };
  for (const Case& c : cases) {
    tokenizer::TokenizerConfig config = TinyConfig();
    c.off(&config.model);
    const auto grads = Gradients(config, "human_accad_walk.bvh");
    std::set<std::string> expected;
    for (const auto& [name, g] : grads) {
      if (HasPart(name, c.unused)) expected.insert(name);
    }
    EXPECT_FALSE(expected.empty()) << c.what;
    EXPECT_EQ(WithoutGradient(grads), expected) << c.what;
  }
}

}  // namespace
}  // namespace anyrig::train
