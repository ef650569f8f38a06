// Fine-tuning: which part each parameter belongs to, freezing, held-out clips, the warning for
// a rig outside the pre-trained statistics, and a tiny tune of the tokenizer and the
// generator end to end on a folder of two fox clips (only the unfrozen parts change; the
// before/after summary is written), with the errors a user can run into.
#include "train/fine_tune.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "generator/model.h"
#include "pipeline/motion_codec.h"
#include "tests/train/train_test_util.h"
#include "train/generator_trainer.h"
#include "train/trainer.h"

namespace anyrig::train {
namespace {

using testing_support::CopyExamples;
using testing_support::LoadModel;
using testing_support::ModelTensors;
using testing_support::ScopedTempDir;
using testing_support::SourceFile;
using testing_support::TinyConfigPath;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

std::string Quaternius(const std::string& name) {
  return std::filesystem::path(DefaultManifest()).parent_path().string() + "/quaternius/" + name;
}

TEST(FineTuneParts, EveryTokenizerParameterBelongsToANamedPart) {
  tokenizer::TokenizerModel model(testing_support::TinyConfig(), testing_support::ExampleStats(), 0);
  std::map<std::string, int64_t> sizes;
  for (const auto& p : model.network->named_parameters()) sizes[TokenizerPart(p.key())] += p.value().numel();
  for (const auto& [part, n] : sizes) {
    EXPECT_NE(std::find(TokenizerParts().begin(), TokenizerParts().end(), part), TokenizerParts().end())
        << part;
  }
  EXPECT_GT(sizes["encoder"], 0);
  EXPECT_GT(sizes["modulation"], 0);
  EXPECT_GT(sizes["decoder"], 0);
  EXPECT_EQ(TokenizerPart("encoder_blocks.0.spatial_mlp.fc1.weight"), "encoder");
  EXPECT_EQ(TokenizerPart("decoder_modulation.psi.weight"), "modulation");
  EXPECT_EQ(TokenizerPart("head.fc2.bias"), "decoder");
}

TEST(FineTuneParts, EveryGeneratorParameterBelongsToANamedPart) {
  auto config = generator::LoadGeneratorConfig(SourceFile("configs/generator/tiny.yaml"));
  ASSERT_TRUE(config.ok()) << config.status().message();
  generator::TokenVocabulary v;
  v.layers = 6;
  v.codebook_size = 32;
  generator::GeneratorModel model(*config, v, 0);
  std::set<std::string> seen;
  for (const auto& p : model.network->named_parameters()) {
    const std::string part = GeneratorPart(p.key());
    EXPECT_NE(part, "other") << p.key();
    seen.insert(part);
  }
  EXPECT_EQ(seen.size(), GeneratorParts().size());
}

TEST(FineTuneParts, FreezingLeavesTheOtherPartsAndNamesBadParts) {
  tokenizer::TokenizerModel model(testing_support::TinyConfig(), testing_support::ExampleStats(), 0);
  auto trainable = TrainableParameters(model.network->named_parameters(), {"encoder"}, false);
  ASSERT_TRUE(trainable.ok()) << trainable.status().message();
  for (const auto& p : model.network->named_parameters()) {
    const bool encoder = TokenizerPart(p.key()) == "encoder";
    EXPECT_EQ(trainable->contains(p.key()), !encoder) << p.key();
    EXPECT_EQ(p.value().requires_grad(), !encoder) << p.key();
  }
  auto unknown = TrainableParameters(model.network->named_parameters(), {"wings"}, false);
  ASSERT_FALSE(unknown.ok());
  EXPECT_TRUE(Contains(unknown.status().message(), "unknown part 'wings'")) << unknown.status().message();
  auto all = TrainableParameters(model.network->named_parameters(),
                                 {"encoder", "modulation", "decoder"}, false);
  ASSERT_FALSE(all.ok());
  EXPECT_TRUE(Contains(all.status().message(), "leaves no parameter")) << all.status().message();
}

TEST(FineTuneData, HoldsOutEveryNthClipOfEachRig) {
  Corpus corpus;
  corpus.rigs.resize(3);
  auto add = [&](const std::string& file, int rig) {
    CorpusClip c;
    c.file = file;
    c.rig = rig;
    c.split = "train";
    corpus.clips.push_back(c);
  };
  for (int i = 0; i < 6; ++i) add("a" + std::to_string(i) + ".bvh", 0);  // every 3rd: 2 held out
  add("b1.bvh", 1);
  add("b0.bvh", 1);  // two clips, fewer than 3: the last in file order is held out
  add("c0.bvh", 2);  // one clip: kept for tuning
  EXPECT_EQ(HoldOutClips(&corpus, 3), 3);
  std::vector<std::string> held;
  for (const CorpusClip& c : corpus.clips) {
    if (c.split == "heldout") held.push_back(c.file);
  }
  EXPECT_EQ(held, (std::vector<std::string>{"a2.bvh", "a5.bvh", "b1.bvh"}));
  EXPECT_EQ(HoldOutClips(&corpus, 0), 0);
}

TEST(FineTuneData, WarnsWhenARigLiesOutsideThePretrainedStatistics) {
  const Corpus& corpus = testing_support::ExampleCorpus();
  const std::vector<int> all = testing_support::AllClips(corpus);
  EXPECT_TRUE(StatisticsWarnings(corpus, all, testing_support::ExampleStats()).empty());
  FeatureStats shifted = testing_support::ExampleStats();
  for (double& m : shifted.dynamic_mean) m += 50.0;
  const auto warnings = StatisticsWarnings(corpus, all, shifted);
  ASSERT_EQ(warnings.size(), corpus.rigs.size());
  EXPECT_TRUE(Contains(warnings[0], "outside the pre-trained statistics")) << warnings[0];
}

class FineTuneTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ANYRIG_REQUIRE_TEXT_ENCODER();
    data_ = dir_.File("fox");
    std::filesystem::create_directories(data_);
    for (const char* name : {"Fox__Gallop.bvh", "Fox__Idle.bvh"}) {
      std::filesystem::copy_file(Quaternius(name), data_ + "/" + name);
    }
    // the pre-trained model: a tiny tokenizer of the example rigs
    pretrain_ = dir_.File("examples");
    CopyExamples(pretrain_, {"fox_walk.bvh", "human_bandai_walk.bvh"});
    TrainTokenizerOptions o = Base("pretrained", 3);
    o.corpus.folder = pretrain_;
    Train(o);
    base_ = o.out_dir + "/model.h5";
  }

  TrainTokenizerOptions Base(const std::string& out, int64_t steps) {
    TrainTokenizerOptions o;
    o.config = TinyConfigPath();
    o.out_dir = dir_.File(out);
    o.steps = steps;
    o.threads = 1;
    o.quiet = true;
    o.validation_split = "";
    return o;
  }

  // What `anyrig finetune tokenizer --data FOLDER --from base` sets.
  TrainTokenizerOptions Tune(const std::string& out, std::vector<std::string> freeze) {
    TrainTokenizerOptions o = Base(out, 3);
    o.config = "";
    o.init_from = base_;
    o.corpus.folder = data_;
    o.holdout_every = 5;
    o.lr = 1e-2;
    o.warmup_steps = 0;
    o.freeze = std::move(freeze);
    return o;
  }

  // A 2-step generator on the base tokenizer's tokens of the captioned example walks.
  TrainGeneratorOptions PretrainGenerator() {
    std::ofstream(pretrain_ + "/fox_walk.txt") << "a fox walks\n";
    std::ofstream(pretrain_ + "/human_bandai_walk.txt") << "a person walks\n";
    TrainGeneratorOptions g;
    g.config = SourceFile("configs/generator/tiny.yaml");
    g.tokenizer = base_;
    g.out_dir = dir_.File("generator");
    g.steps = 2;
    g.threads = 1;
    g.quiet = true;
    g.validation_split = "";
    g.corpus.folder = pretrain_;
    return g;
  }

  std::string Train(const TrainTokenizerOptions& o) {
    std::ostringstream log;
    const Status s = TrainTokenizer(o, log);
    EXPECT_TRUE(s.ok()) << s.message() << "\n" << log.str();
    return log.str();
  }

  ScopedTempDir dir_;
  std::string data_, pretrain_, base_;
};

TEST_F(FineTuneTest, TuningChangesOnlyTheUnfrozenPartsAndComparesBeforeAndAfter) {
  const TrainTokenizerOptions o = Tune("tuned", {"encoder", "codebooks"});
  const std::string log = Train(o);
  auto before = LoadModel(base_);
  auto after = LoadModel(o.out_dir + "/model.h5");
  ASSERT_TRUE(before && after);
  const auto tb = ModelTensors(*before), ta = ModelTensors(*after);
  int changed = 0;
  for (const auto& [name, t] : tb) {
    const std::string part = TokenizerPart(name);
    if (part == "encoder" || part == "codebooks") {
      EXPECT_TRUE(torch::equal(t, ta.at(name))) << name << " is frozen but changed";
    } else if (!torch::equal(t, ta.at(name))) {
      ++changed;
    }
  }
  EXPECT_GT(changed, 10) << "the decoder and modulation should have moved";
  // the statistics stay the pre-trained model's
  EXPECT_EQ(after->stats().dynamic_mean, before->stats().dynamic_mean);
  EXPECT_TRUE(Contains(log, "frozen: encoder codebooks")) << log;
  EXPECT_TRUE(Contains(log, "held-out heldout clips: 1")) << log;
  EXPECT_TRUE(Contains(log, "before: JR ")) << log;
  EXPECT_TRUE(Contains(log, "after:  JR ")) << log;
}

TEST_F(FineTuneTest, FromScratchKeepsTheConfigAndStatisticsButNotTheWeights) {
  TrainTokenizerOptions o = Tune("scratch", {});
  o.reinitialize = true;
  o.steps = 0;
  Train(o);
  auto before = LoadModel(base_);
  auto after = LoadModel(o.out_dir + "/model.h5");
  ASSERT_TRUE(before && after);
  EXPECT_EQ(after->stats().dynamic_mean, before->stats().dynamic_mean);
  EXPECT_EQ(tokenizer::TokenizerConfigToYaml(after->config()).substr(0, 200),
            tokenizer::TokenizerConfigToYaml(before->config()).substr(0, 200));
  EXPECT_FALSE(testing_support::DifferentTensors(*before, *after).empty());
}

TEST_F(FineTuneTest, AFolderWithoutAUsableClipIsAClearError) {
  const std::string empty = dir_.File("empty");
  std::filesystem::create_directories(empty);
  TrainTokenizerOptions o = Tune("none", {});
  o.corpus.folder = empty;
  std::ostringstream log;
  Status s = TrainTokenizer(o, log);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), "no .bvh file")) << s.message();
  // a clip of one frame is no usable clip either
  std::ifstream in(Quaternius("Fox__Idle.bvh"));
  std::stringstream text;
  text << in.rdbuf();
  std::string bvh = text.str();
  const size_t motion = bvh.find("MOTION");
  const size_t frame_time = bvh.find('\n', bvh.find("Frame Time:", motion));
  const size_t first = bvh.find('\n', frame_time + 1);
  std::string one = bvh.substr(0, motion) + "MOTION\nFrames: 1\n" +
                    bvh.substr(bvh.find("Frame Time:", motion), first - bvh.find("Frame Time:", motion) + 1);
  std::ofstream(empty + "/one_frame.bvh") << one;
  s = TrainTokenizer(o, log);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), "no usable clip")) << s.message();
  EXPECT_FALSE(std::filesystem::exists(o.out_dir + "/model.h5"));
}

TEST_F(FineTuneTest, TheGeneratorTunesOnCaptionedClipsWithItsPartsFrozen) {
  std::ofstream(data_ + "/Fox__Gallop.txt") << "a fox gallops\nthe fox runs fast\n";
  std::ofstream(data_ + "/captions.jsonl")
      << R"({"file": "Fox__Idle.bvh", "captions": ["a fox stands idle"]})" "\n";
  // the pre-trained generator: a few steps on the example rigs' walks
  const TrainGeneratorOptions g = PretrainGenerator();
  std::ostringstream log0;
  Status s = TrainGenerator(g, log0);
  ASSERT_TRUE(s.ok()) << s.message() << log0.str();
  TrainGeneratorOptions t = g;
  t.config = "";
  t.init_from = g.out_dir + "/model.h5";
  t.out_dir = dir_.File("generator_tuned");
  t.corpus.folder = data_;
  t.holdout_every = 5;
  t.lr = 1e-2;
  t.warmup_steps = 1;
  t.freeze = {"masked_transformer", "rig_encoder"};
  std::ostringstream log;
  s = TrainGenerator(t, log);
  ASSERT_TRUE(s.ok()) << s.message() << log.str();
  auto before = generator::LoadGeneratorModel(t.init_from);
  auto after = generator::LoadGeneratorModel(t.out_dir + "/model.h5");
  ASSERT_TRUE(before.ok()) << before.status().message();
  ASSERT_TRUE(after.ok()) << after.status().message();
  auto pb = (*before)->network->named_parameters(), pa = (*after)->network->named_parameters();
  int changed = 0;
  for (const auto& p : pb) {
    const std::string part = GeneratorPart(p.key());
    const bool same = torch::equal(p.value(), pa[p.key()]);
    if (part == "masked_transformer" || part == "rig_encoder") {
      EXPECT_TRUE(same) << p.key();
    } else if (!same) {
      ++changed;
    }
  }
  EXPECT_GT(changed, 5);
  EXPECT_TRUE(Contains(log.str(), "3 captions")) << log.str();
  EXPECT_TRUE(Contains(log.str(), "held-out heldout clips: 1")) << log.str();
  EXPECT_TRUE(Contains(log.str(), "before: masked ")) << log.str();
  // without captions the generator cannot tune
  std::filesystem::remove(data_ + "/Fox__Gallop.txt");
  std::filesystem::remove(data_ + "/captions.jsonl");
  t.out_dir = dir_.File("generator_uncaptioned");
  s = TrainGenerator(t, log);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), "no training clip with a caption")) << s.message();
}

TEST_F(FineTuneTest, TheGeneratorContinuesOnTheTokensOfAFurtherTrainedTokenizerOnlyWhenAsked) {
  const TrainGeneratorOptions g = PretrainGenerator();
  std::ostringstream log;
  ASSERT_TRUE(TrainGenerator(g, log).ok()) << log.str();
  // the tokenizer trained two steps further: another model hash
  TrainTokenizerOptions more = Base("pretrained_more", 5);
  more.init_from = base_;
  more.corpus.folder = pretrain_;
  Train(more);
  TrainGeneratorOptions c = g;
  c.tokenizer = more.out_dir + "/model.h5";
  c.init_from = g.out_dir + "/model.h5";
  c.out_dir = dir_.File("generator_continued");
  Status s = TrainGenerator(c, log);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), "another tokenizer")) << s.message();
  EXPECT_TRUE(Contains(s.message(), "--new-tokenizer")) << s.message();
  EXPECT_FALSE(std::filesystem::exists(c.out_dir + "/model.h5"));
  c.new_tokenizer = true;
  s = TrainGenerator(c, log);
  ASSERT_TRUE(s.ok()) << s.message() << log.str();
  auto before = generator::LoadGeneratorModel(c.init_from);
  auto after = generator::LoadGeneratorModel(c.out_dir + "/model.h5");
  ASSERT_TRUE(before.ok() && after.ok());
  auto codec = pipeline::MotionCodec::Load(c.tokenizer, testing_support::Encoder());
  ASSERT_TRUE(codec.ok()) << codec.status().message();
  EXPECT_EQ((*after)->vocabulary().tokenizer_hash, (*codec)->model_hash());
  EXPECT_NE((*after)->vocabulary().tokenizer_hash, (*before)->vocabulary().tokenizer_hash);
  // it started from the old weights (a fresh model of seed 0 would differ by far more)
  double moved = 0, norm = 0;
  auto pb = (*before)->network->named_parameters(), pa = (*after)->network->named_parameters();
  for (const auto& p : pb) {
    moved += (pa[p.key()] - p.value()).pow(2).sum().item<double>();
    norm += p.value().pow(2).sum().item<double>();
  }
  EXPECT_LT(moved, 0.05 * norm) << moved << " of " << norm;
}

}  // namespace
}  // namespace anyrig::train
