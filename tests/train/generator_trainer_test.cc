// The generator's data and training loop, and text -> motion, on a manifest of example clips
// with captions, a tiny tokenizer trained here and the tiny generator config: the token
// corpus, loops, that a few steps lower the loss, bit-for-bit resume, determinism of
// generation with a seed, and every bad request.
#include "train/generator_trainer.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "generator/model.h"
#include "pipeline/motion_codec.h"
#include "pipeline/motion_generator.h"
#include "skeleton/kinematics.h"
#include "tests/train/train_test_util.h"
#include "train/generator_probes.h"
#include "train/trainer.h"

namespace anyrig::train {
namespace {

using testing_support::CopyExamples;
using testing_support::LoggedLosses;
using testing_support::ScopedTempDir;
using testing_support::SourceFile;
using testing_support::TinyConfigPath;

// Once per process: a folder of example clips with a captioned manifest and two tiny
// tokenizers (seeds 0 and 1) trained on it.
struct Fixture {
  ScopedTempDir dir;
  std::string data, manifest, tokenizer, other_tokenizer;
};

const Fixture& Shared() {
  static const std::unique_ptr<Fixture> f = [] {  // its folder is removed at exit
    auto x = std::make_unique<Fixture>();
    x->data = x->dir.File("data");
    CopyExamples(x->data, {"fox_walk.bvh", "human_bandai_walk.bvh", "human_cmu_walk.bvh",
                           "spider_walk.bvh"});
    x->manifest = x->data + "/manifest.jsonl";
    std::ofstream m(x->manifest);
    m << R"({"file": "fox_walk.bvh", "species": "fox", "family": "quadruped", "skeleton": "", "captions": ["a fox walks", "a fox trots forward"], "split": "train"})" "\n"
      << R"({"file": "human_bandai_walk.bvh", "species": "human", "family": "human", "skeleton": "bandai", "captions": ["a person walks", "someone walks forward"], "split": "train"})" "\n"
      << R"({"file": "human_cmu_walk.bvh", "species": "human", "family": "human", "skeleton": "cmu", "captions": ["a man walks"], "split": "train"})" "\n"
      << R"({"file": "spider_walk.bvh", "species": "spider", "family": "arachnid", "skeleton": "", "captions": ["a spider crawls"], "split": "test"})" "\n";
    m.close();
    for (int seed : {0, 1}) {
      TrainTokenizerOptions o;
      o.config = TinyConfigPath();
      o.out_dir = x->dir.File("tokenizer" + std::to_string(seed));
      o.steps = 2;
      o.seed = seed;
      o.threads = 1;
      o.quiet = true;
      o.corpus.folder = x->data;
      o.validation_split = "";
      std::ostringstream log;
      const Status s = TrainTokenizer(o, log);
      EXPECT_TRUE(s.ok()) << s.message();
      (seed == 0 ? x->tokenizer : x->other_tokenizer) = o.out_dir + "/model.h5";
    }
    return x;
  }();
  return *f;
}

class GeneratorTrainerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!testing_support::HaveTextEncoder()) GTEST_SKIP() << "no text encoder weights";
    Shared();
  }

  TrainGeneratorOptions Options(const std::string& out, int64_t steps, uint64_t seed = 0) {
    TrainGeneratorOptions o;
    o.config = SourceFile("configs/generator/tiny.yaml");
    o.tokenizer = Shared().tokenizer;
    o.out_dir = dir_.File(out);
    o.steps = steps;
    o.seed = seed;
    o.threads = 1;
    o.quiet = true;
    o.corpus.manifest = Shared().manifest;
    return o;
  }

  std::string Train(const TrainGeneratorOptions& o) {
    std::ostringstream log;
    const Status s = TrainGenerator(o, log);
    EXPECT_TRUE(s.ok()) << s.message() << "\n" << log.str();
    return log.str();
  }

  ScopedTempDir dir_;
};

std::map<std::string, torch::Tensor> Weights(const std::string& path) {
  auto m = generator::LoadGeneratorModel(path);
  EXPECT_TRUE(m.ok()) << m.status().message();
  std::map<std::string, torch::Tensor> out;
  if (!m.ok()) return out;
  for (const auto& p : (*m)->network->named_parameters()) out[p.key()] = p.value().clone();
  return out;
}

TEST(LoopTest, ALoopRepeatsFromItsSecondFrame) {
  torch::Tensor f = torch::rand({10, 3, 26});
  f[9] = f[0];
  EXPECT_TRUE(IsLoop(f));
  const torch::Tensor r = RepeatLoop(f, 25);
  EXPECT_EQ(r.size(0), 28);  // 10 + 9 + 9
  EXPECT_TRUE(torch::equal(r.narrow(0, 10, 9), f.narrow(0, 1, 9)));
  f[9] = f[0] + 0.5;
  EXPECT_FALSE(IsLoop(f));
}

TEST_F(GeneratorTrainerTest, WritesModelCheckpointTokensAndLog) {
  const std::string log = Train(Options("run", 4));
  for (const char* f : {"model.h5", "checkpoint.h5", "tokens_loop4.h5", "corpus.h5"}) {
    EXPECT_TRUE(std::filesystem::exists(dir_.File(std::string("run/") + f))) << f;
  }
  EXPECT_NE(log.find("train generator: config tiny"), std::string::npos) << log;
  EXPECT_NE(log.find("3 training sequences (2 creature loops repeated to 4 s, 0 mirrored, 0 caption segments)"), std::string::npos) << log;
  EXPECT_NE(log.find("validate step 4"), std::string::npos) << log;  // the spider is the test split
  auto m = generator::LoadGeneratorModel(dir_.File("run/model.h5"));
  ASSERT_TRUE(m.ok());
  auto codec = pipeline::MotionCodec::Load(Shared().tokenizer, testing_support::Encoder());
  ASSERT_TRUE(codec.ok());
  EXPECT_EQ((*m)->vocabulary().tokenizer_hash, (*codec)->model_hash());
}

TEST_F(GeneratorTrainerTest, AFewStepsLowerTheLoss) {
  TrainGeneratorOptions o = Options("run", 40);
  const auto losses = LoggedLosses(Train(o));
  ASSERT_GE(losses.size(), 4u);
  EXPECT_LT(losses.back().second, 0.9 * losses.front().second)
      << losses.front().second << " -> " << losses.back().second;
}

TEST_F(GeneratorTrainerTest, AResumedRunEqualsAnUninterruptedOne) {
  Train(Options("whole", 8, 3));
  Train(Options("split", 4, 3));
  TrainGeneratorOptions more = Options("split", 8, 3);
  more.resume = true;
  Train(more);
  const auto a = Weights(dir_.File("whole/model.h5")), b = Weights(dir_.File("split/model.h5"));
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, t] : a) EXPECT_TRUE(torch::equal(t, b.at(name))) << name;
  const auto c = Weights([&] {
    Train(Options("seed4", 8, 4));
    return dir_.File("seed4/model.h5");
  }());
  bool differs = false;
  for (const auto& [name, t] : a) differs = differs || !torch::equal(t, c.at(name));
  EXPECT_TRUE(differs);
}

// train.mirror and train.segments: every mirrorable training clip also appears mirrored with its
// captions' sides swapped, and each caption segment is a sequence cut from its clip's tokens.
TEST_F(GeneratorTrainerTest, MirroredClipsAndCaptionSegmentsJoinTheTokenCorpus) {
  const std::string data = dir_.File("data");
  CopyExamples(data, {"human_bandai_walk.bvh", "human_cmu_walk.bvh"});
  {
    std::ofstream m(data + "/manifest.jsonl");
    m << R"({"file": "human_bandai_walk.bvh", "species": "human", "family": "human", "skeleton": "bandai", "captions": ["a person waves the left hand"], "split": "train", "segments": [{"start_s": 0.4, "end_s": 1.6, "captions": ["steps off with the right foot"]}]})" "\n"
      << R"({"file": "human_cmu_walk.bvh", "species": "human", "family": "human", "skeleton": "cmu", "captions": ["a man walks"], "split": "test"})" "\n";
  }
  auto codec = pipeline::MotionCodec::Load(Shared().tokenizer, testing_support::Encoder());
  ASSERT_TRUE(codec.ok()) << codec.status().message();
  CorpusOptions co;
  co.manifest = data + "/manifest.jsonl";
  co.splits = {"train", "test"};
  co.verbose = false;
  auto corpus = LoadCorpus(co, (*codec)->model().config().data, testing_support::Encoder());
  ASSERT_TRUE(corpus.ok()) << corpus.status().message();
  TokenCorpusOptions options;
  options.mirror = true;
  options.segments = ManifestSegments(co.manifest);
  options.verbose = false;
  options.cache = dir_.File("tokens.h5");
  auto tokens = BuildTokenCorpus(**codec, *corpus, testing_support::Encoder(), options);
  ASSERT_TRUE(tokens.ok()) << tokens.status().message();
  // bandai, its segment, cmu (test: not mirrored), mirrored bandai and its segment
  ASSERT_EQ(tokens->sequences.size(), 5u);
  const auto caption = [&](const TokenSequence& s) { return tokens->captions[s.captions.at(0)]; };
  const TokenSequence &whole = tokens->sequences[0], &part = tokens->sequences[1];
  EXPECT_EQ(whole.file, "human_bandai_walk.bvh");
  EXPECT_TRUE(part.segment);
  EXPECT_EQ(caption(part), "steps off with the right foot");
  // 0.4 s .. 1.6 s at 5 tokens per second: tokens 2 .. 8
  EXPECT_TRUE(torch::equal(part.tokens, whole.tokens.narrow(0, 2, 6)));
  EXPECT_EQ(tokens->sequences[2].split, "test");
  const TokenSequence &mirrored = tokens->sequences[3], &mirrored_part = tokens->sequences[4];
  EXPECT_TRUE(mirrored.mirrored);
  EXPECT_EQ(mirrored.file, "human_bandai_walk.bvh (mirrored)");
  EXPECT_EQ(caption(mirrored), "a person waves the right hand");
  EXPECT_EQ(caption(mirrored_part), "steps off with the left foot");
  EXPECT_FALSE(torch::equal(mirrored.tokens, whole.tokens));
  EXPECT_EQ(mirrored.tokens.sizes(), whole.tokens.sizes());
  // Built again, from its cache: the same tokens.
  auto again = BuildTokenCorpus(**codec, *corpus, testing_support::Encoder(), options);
  ASSERT_TRUE(again.ok()) << again.status().message();
  ASSERT_EQ(again->sequences.size(), 5u);
  EXPECT_TRUE(torch::equal(again->sequences[3].tokens, mirrored.tokens));
  // Without mirroring the cache is of other clips: rebuilt, 3 sequences.
  options.mirror = false;
  auto plain = BuildTokenCorpus(**codec, *corpus, testing_support::Encoder(), options);
  ASSERT_TRUE(plain.ok()) << plain.status().message();
  EXPECT_EQ(plain->sequences.size(), 3u);
}

// train.weight_average and train.patience: validation sees the average; the best validated
// weights are kept in best.h5 and become the run's model; a run stops once validation stops
// improving.
TEST_F(GeneratorTrainerTest, WeightAverageAndEarlyStopKeepTheBestValidatedModel) {
  const std::string config = dir_.File("averaged.yaml");
  {
    std::ifstream in(SourceFile("configs/generator/tiny.yaml"));
    std::stringstream text;
    text << in.rdbuf();
    std::string yaml = text.str();
    const std::string at = "train:\n";
    yaml.insert(yaml.find(at) + at.size(),
                "  weight_average: 0.9\n  patience: 2\n  mirror: true\n");
    std::string v = "validate_every: 10";
    yaml.replace(yaml.find(v), v.size(), "validate_every: 2");
    std::ofstream(config) << yaml;
  }
  TrainGeneratorOptions o = Options("averaged", 60);
  o.config = config;
  const std::string log = Train(o);
  EXPECT_NE(log.find("best so far: step 2"), std::string::npos) << log;
  EXPECT_NE(log.find(" mirrored, "), std::string::npos) << log;
  const size_t done = log.find("(the best validated: step ");
  ASSERT_NE(done, std::string::npos) << log;
  const auto best = Weights(dir_.File("averaged/best.h5"));
  const auto shipped = Weights(dir_.File("averaged/model.h5"));
  ASSERT_EQ(best.size(), shipped.size());
  for (const auto& [name, t] : best) EXPECT_TRUE(torch::equal(t, shipped.at(name))) << name;
  // The raw weights of the checkpoint are not the average the model holds.
  const auto raw = Weights(dir_.File("averaged/checkpoint.h5"));
  bool differs = false;
  for (const auto& [name, t] : raw) differs = differs || !torch::equal(t, shipped.at(name));
  EXPECT_TRUE(differs);
  // Two generator files average into one; another network does not mix.
  auto a = generator::LoadGeneratorModel(dir_.File("averaged/model.h5"));
  auto b = generator::LoadGeneratorModel(dir_.File("averaged/checkpoint.h5"));
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_TRUE(generator::AverageGeneratorParameters({a->get(), b->get()}, **b).ok());
  const std::string name = raw.begin()->first;
  EXPECT_TRUE(torch::allclose((*b)->network->named_parameters(true)[name],
                              (shipped.at(name) + raw.at(name)) / 2, 1e-6, 1e-6));
  generator::GeneratorConfig wide = (*a)->config();
  wide.model.width = 64;
  generator::GeneratorModel other(wide, (*a)->vocabulary(), 0);
  EXPECT_FALSE(generator::CheckSameGeneratorNetwork(other, **a).ok());
}

// MotionProbe's turn and root-height measures on a real walk, then on the walk turned through
// 180 degrees about the rig's up axis over its length and lowered at its end.
TEST_F(GeneratorTrainerTest, MeasureMotionSeesTurnsAndTheRootGoingDown) {
  auto codec = pipeline::MotionCodec::Load(Shared().tokenizer, testing_support::Encoder());
  ASSERT_TRUE(codec.ok()) << codec.status().message();
  auto clip = (*codec)->PrepareClip(testing_support::ExampleRig("human_bandai_walk.bvh"));
  ASSERT_TRUE(clip.ok()) << clip.status().message();
  const pipeline::PreparedRig& rig = clip->target;
  const Motion& walk = clip->source_motion;
  auto base = MeasureMotion(rig, walk);
  ASSERT_TRUE(base.ok()) << base.status().message();
  EXPECT_LT(std::abs(base->heading_change), 40);
  EXPECT_GT(base->root_height_median, 0.8);
  EXPECT_LT(base->root_height_median, 1.2);
  EXPECT_GE(base->left_foot_lift, 0);
  Motion turned = walk;
  const int T = walk.num_frames;
  const Eigen::Vector3d up = rig.canonical.up;
  for (int t = 0; t < T; ++t) {
    const Eigen::Quaterniond yaw(Eigen::AngleAxisd(M_PI * t / (T - 1), up));
    turned.rotation(t, 0) = yaw * walk.rotation(t, 0);
    if (t >= T * 9 / 10) turned.translation(t, 0) -= 0.3 * rig.canonical.height * up;
  }
  auto probe = MeasureMotion(rig, turned);
  ASSERT_TRUE(probe.ok()) << probe.status().message();
  EXPECT_GT(std::abs(probe->heading_change), 120) << probe->heading_change;
  EXPECT_LT(probe->root_height_end, base->root_height_end - 0.3);
}

class GenerateTest : public GeneratorTrainerTest {
 protected:
  void SetUp() override {
    GeneratorTrainerTest::SetUp();
    if (IsSkipped()) return;
    Train(Options("run", 6));
    auto codec = pipeline::MotionCodec::Load(Shared().tokenizer, testing_support::Encoder());
    ASSERT_TRUE(codec.ok()) << codec.status().message();
    codec_ = std::move(codec).value();
    auto gen = pipeline::MotionGenerator::Load(dir_.File("run/model.h5"), codec_.get(),
                                               testing_support::Encoder());
    ASSERT_TRUE(gen.ok()) << gen.status().message();
    generator_ = std::move(gen).value();
    auto rig = codec_->PrepareRig(testing_support::ExampleRig("spider_walk.bvh"));
    ASSERT_TRUE(rig.ok()) << rig.status().message();
    rig_ = std::move(rig).value();
  }
  std::unique_ptr<pipeline::MotionCodec> codec_;
  std::unique_ptr<pipeline::MotionGenerator> generator_;
  pipeline::PreparedRig rig_;
};

TEST_F(GenerateTest, DeterministicWithASeedOnAnUnseenRig) {
  pipeline::GenerateRequest r;
  r.text = "a spider walks";
  r.seconds = 2;
  r.seed = 7;
  r.fps = 30;
  auto a = generator_->Generate(r, rig_), b = generator_->Generate(r, rig_);
  ASSERT_TRUE(a.ok()) << a.status().message();
  ASSERT_TRUE(b.ok());
  EXPECT_TRUE(torch::equal(a->tokens, b->tokens));
  EXPECT_EQ(a->tokens.size(0), 10);  // 2 s at 5 tokens/s
  EXPECT_EQ(a->tokens.size(1), 6);
  EXPECT_EQ(a->motion.num_joints, rig_.source.num_joints());
  EXPECT_EQ(a->motion.num_frames, 60);  // exactly the 2 s asked for at 30 fps
  EXPECT_DOUBLE_EQ(a->motion.fps, 30);
  r.seed = 8;
  auto c = generator_->Generate(r, rig_);
  ASSERT_TRUE(c.ok());
  EXPECT_FALSE(torch::equal(a->tokens, c->tokens));
  // without seconds the length estimator decides: some length within 60 s
  r.seconds = 0;
  auto d = generator_->Generate(r, rig_);
  ASSERT_TRUE(d.ok()) << d.status().message();
  EXPECT_GE(d->tokens.size(0), 2);
  EXPECT_LE(d->seconds, 60.0);
}

TEST_F(GenerateTest, BadRequestsAreClearErrors) {
  pipeline::GenerateRequest r;
  r.seconds = 2;
  for (const std::string& text : {std::string(""), std::string("   \t"), std::string(1001, 'a')}) {
    r.text = text;
    auto out = generator_->Generate(r, rig_);
    ASSERT_FALSE(out.ok());
    EXPECT_NE(out.status().message().find("text"), std::string::npos) << out.status().message();
  }
  r.text = "a spider walks";
  r.seconds = 61;
  auto long_clip = generator_->Generate(r, rig_);
  ASSERT_FALSE(long_clip.ok());
  EXPECT_NE(long_clip.status().message().find("(0, 60]"), std::string::npos);
  // a generator and a tokenizer that do not belong together
  auto other = pipeline::MotionCodec::Load(Shared().other_tokenizer, testing_support::Encoder());
  ASSERT_TRUE(other.ok());
  auto mismatched = pipeline::MotionGenerator::Load(dir_.File("run/model.h5"), other->get(),
                                                    testing_support::Encoder());
  ASSERT_FALSE(mismatched.ok());
  EXPECT_NE(mismatched.status().message().find("another tokenizer"), std::string::npos)
      << mismatched.status().message();
}

}  // namespace
}  // namespace anyrig::train
