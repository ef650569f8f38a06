// The training loop on a folder of example clips with the tiny config: what it writes, that
// a few steps lower the loss, that a resumed run equals an uninterrupted one bit for bit, that
// the seed decides everything, and its options (init-from, half models, VAE, validation).
#include "train/trainer.h"

#include <gtest/gtest.h>

#include <regex>
#include <sstream>

#include "tests/train/train_test_util.h"
#include "tokenizer/hdf5_io.h"
#include "train/losses.h"
#include "train/sampler.h"

namespace anyrig::train {
namespace {

using testing_support::CopyExamples;
using testing_support::DifferentTensors;
using testing_support::LoadModel;
using testing_support::LoggedLosses;
using testing_support::ScopedTempDir;
using testing_support::TinyConfigPath;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

class TrainerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!testing_support::HaveTextEncoder()) GTEST_SKIP() << "no text encoder weights";
    data_ = dir_.File("data");
    CopyExamples(data_, {"fox_walk.bvh", "human_accad_walk.bvh", "human_cmu_walk.bvh"});
  }

  TrainTokenizerOptions Options(const std::string& out, int64_t steps, uint64_t seed = 0) {
    TrainTokenizerOptions o;
    o.config = TinyConfigPath();
    o.out_dir = dir_.File(out);
    o.steps = steps;
    o.seed = seed;
    o.threads = 1;
    o.quiet = true;
    o.corpus.folder = data_;
    o.validation_split = "";
    return o;
  }

  // Runs the training; returns its log.
  std::string Train(const TrainTokenizerOptions& o) {
    std::ostringstream log;
    const Status s = TrainTokenizer(o, log);
    EXPECT_TRUE(s.ok()) << s.message() << "\n" << log.str();
    return log.str();
  }

  // data/manifest.jsonl: the fox and the ACCAD walk to train on, the CMU walk to test on.
  void WriteManifestWithATestClip() {
  testing_support::WriteText(
      dir_.File("data/manifest.jsonl"),
      R"({"file": "fox_walk.bvh", "species": "fox", "family": "quadruped", "split": "train"})"
      "\n"
      R"({"file": "human_accad_walk.bvh", "species": "human", "family": "human", "split": "train"})"
      "\n"
      R"({"file": "human_cmu_walk.bvh", "species": "human", "family": "human", "split": "test"})"
      "\n");
  }

  // 5 steps of `config` on data/manifest.jsonl (WriteManifestWithATestClip), validated on its test clip.
  TrainTokenizerOptions ManifestRun(const std::string& out, const std::string& config) {
    TrainTokenizerOptions o = Options(out, 5);
    o.config = config;
    o.corpus.folder.clear();
    o.corpus.manifest = dir_.File("data/manifest.jsonl");
    o.validation_split = "test";
    return o;
  }

  // The run `o` stopped by its time budget after one step, then resumed; its model.
  std::unique_ptr<tokenizer::TokenizerModel> StoppedAfterOneStepThenResumed(TrainTokenizerOptions o) {
    o.max_minutes = 1e-9;
    Train(o);
    o.max_minutes = 0;
    o.resume = true;
    Train(o);
    return LoadModel(o.out_dir + "/model.h5");
  }

  std::string ConfigWith(const std::string& name, const std::string& extra) {
    const std::string path = dir_.File(name);
    testing_support::WriteText(path, testing_support::ReadText(TinyConfigPath()) + extra);
    return path;
  }

  ScopedTempDir dir_;
  std::string data_;
};

TEST_F(TrainerTest, WritesModelCheckpointCacheAndLog) {
  const TrainTokenizerOptions o = Options("run", 3);
  const std::string log = Train(o);
  for (const char* f : {"model.h5", "checkpoint.h5", "corpus.h5"}) {
    EXPECT_TRUE(std::filesystem::exists(o.out_dir + "/" + f)) << f;
  }
  EXPECT_TRUE(Contains(log, "train tokenizer: config tiny, 39")) << log;
  EXPECT_TRUE(Contains(log, "3 training clips on 3 rigs")) << log;
  EXPECT_TRUE(Contains(log, "steps 0 -> 3, seed 0, threads 1")) << log;
  const auto losses = LoggedLosses(log);
  ASSERT_EQ(losses.size(), 3u) << log;  // log_every 1
  for (size_t i = 0; i < losses.size(); ++i) {
    EXPECT_EQ(losses[i].first, static_cast<int>(i) + 1);
    EXPECT_TRUE(std::isfinite(losses[i].second));
  }
  EXPECT_TRUE(Contains(log, "done: step 3, model " + o.out_dir + "/model.h5")) << log;
  // The model: trained steps recorded, codebooks initialised from data.
  auto model = LoadModel(o.out_dir + "/model.h5");
  ASSERT_TRUE(model);
  EXPECT_TRUE(model->network->quantizer()->initialized());
  EXPECT_EQ(model->config().train.steps, 3);
  auto reader = tokenizer::Hdf5Reader::Open(o.out_dir + "/model.h5");
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->ReadString("", "trained_steps").value(), "3");
  // The checkpoint: the same weights, the step and Adam's moments of every parameter.
  tokenizer::TrainingState state;
  auto checkpoint = tokenizer::LoadTokenizerModel(o.out_dir + "/checkpoint.h5", &state);
  ASSERT_TRUE(checkpoint.ok()) << checkpoint.status().message();
  EXPECT_EQ(state.step, 3);
  EXPECT_TRUE(DifferentTensors(**checkpoint, *model).empty());
  for (const auto& p : model->network->named_parameters()) {
    std::string key = p.key();
    std::replace(key.begin(), key.end(), '.', '/');
    ASSERT_TRUE(state.tensors.count("adam/m/" + key)) << key;
    ASSERT_TRUE(state.tensors.count("adam/v/" + key)) << key;
    EXPECT_EQ(state.tensors.at("adam/v/" + key).sizes(), p.value().sizes());
    EXPECT_GT(state.tensors.at("adam/v/" + key).abs().max().item<double>(), 0) << key;
  }
}

// Loss of `model` on fixed windows of `corpus` (all layers quantised), in eval mode.
double FixedWindowLoss(tokenizer::TokenizerModel& model, const Corpus& corpus) {
  torch::NoGradGuard no_grad;
  model.network->eval();
  WindowSampler sampler(corpus, testing_support::AllClips(corpus), model.config().data,
                        model.config().bottleneck.downsample);
  double total = 0, windows = 0;
  for (const SubBatch& sb : sampler.Fixed(10)) {
    auto rig = pipeline::MakeRigTensors(corpus.rigs[sb.rig], model.stats(), 512);
    EXPECT_TRUE(rig.ok());
    const torch::Tensor input = model.NormalizeInput(sb.features, *rig);
    const auto enc = model.network->Encode(input, *rig);
    const int64_t B = enc.latent.size(0), Tq = enc.latent.size(1);
    const auto q = model.network->quantizer()->forward(enc.latent.reshape({B * Tq, -1}),
                                                       model.config().bottleneck.layers, false);
    const torch::Tensor out = model.network->Decode(q.quantized.view(enc.latent.sizes()), *rig);
    total += ReconstructionLoss(model, sb.features, input, out, *rig).total.item<double>() * B;
    windows += B;
  }
  return total / windows;
}

TEST_F(TrainerTest, AFewStepsLowerTheLoss) {
  const TrainTokenizerOptions o = Options("run", 30);
  const std::string log = Train(o);
  const auto losses = LoggedLosses(log);
  ASSERT_EQ(losses.size(), 30u) << log;
  auto mean = [&](size_t from, size_t n) {
    double s = 0;
    for (size_t i = from; i < from + n; ++i) s += losses[i].second;
    return s / n;
  };
  EXPECT_LT(mean(25, 5), 0.8 * mean(0, 5)) << log;
  // On the same windows: the trained model against the model the run started from.
  auto trained = LoadModel(o.out_dir + "/model.h5");
  ASSERT_TRUE(trained);
  tokenizer::TokenizerModel initial(trained->config(), trained->stats(), o.seed);
  CorpusOptions corpus_options = o.corpus;
  corpus_options.cache = o.out_dir + "/corpus.h5";
  corpus_options.verbose = false;
  auto corpus = LoadCorpus(corpus_options, trained->config().data, testing_support::Encoder());
  ASSERT_TRUE(corpus.ok()) << corpus.status().message();
  const double before = FixedWindowLoss(initial, *corpus);
  const double after = FixedWindowLoss(*trained, *corpus);
  EXPECT_LT(after, 0.9 * before) << "before " << before << ", after " << after;
}

TEST_F(TrainerTest, AResumedRunEqualsAnUninterruptedOne) {
  const std::string straight = Train(Options("straight", 6));
  // The same run stopped by its time budget after the first step, then resumed.
  TrainTokenizerOptions first = Options("resumed", 6);
  first.max_minutes = 1e-9;
  const std::string log1 = Train(first);
  EXPECT_TRUE(Contains(log1, "time budget of 1e-09 min used at step 1")) << log1;
  tokenizer::TrainingState state;
  ASSERT_TRUE(tokenizer::LoadTokenizerModel(first.out_dir + "/checkpoint.h5", &state).ok());
  EXPECT_EQ(state.step, 1);
  TrainTokenizerOptions second = Options("resumed", 6);
  second.resume = true;
  const std::string log2 = Train(second);
  EXPECT_TRUE(Contains(log2, "steps 1 -> 6")) << log2;
  EXPECT_TRUE(Contains(log2, "resumed")) << log2;
  EXPECT_EQ(LoggedLosses(log2).size(), 5u) << log2;
  auto a = LoadModel(dir_.File("straight/model.h5"));
  auto b = LoadModel(dir_.File("resumed/model.h5"));
  ASSERT_TRUE(a && b);
  EXPECT_EQ(DifferentTensors(*a, *b), std::vector<std::string>{});
  EXPECT_EQ(a->Hash(), b->Hash());
  // The logged losses of steps 2..6 agree too.
  const auto la = LoggedLosses(straight);
  const auto lb = LoggedLosses(log2);
  ASSERT_EQ(la.size(), 6u);
  for (size_t i = 0; i < lb.size(); ++i) EXPECT_EQ(lb[i].second, la[i + 1].second) << i;
}

// Regression test of a fixed bug (train/trainer.cc, TrainTokenizer): on --resume the loop runs to the *checkpoint's*
// train.steps (cfg = model->config(), loaded from the checkpoint), so --steps (and --batch)
// are ignored: a run trained for 3 steps and resumed with --steps 6 stops at once at step 3.
TEST_F(TrainerTest, ResumingWithMoreStepsContinuesToThem) {
  Train(Options("straight", 6));
  Train(Options("resumed", 3));
  TrainTokenizerOptions more = Options("resumed", 6);
  more.resume = true;
  const std::string log = Train(more);
  EXPECT_TRUE(Contains(log, "steps 3 -> 6")) << log;
  EXPECT_TRUE(Contains(log, "done: step 6")) << log;
  auto a = LoadModel(dir_.File("straight/model.h5"));
  auto b = LoadModel(dir_.File("resumed/model.h5"));
  ASSERT_TRUE(a && b);
  EXPECT_EQ(DifferentTensors(*a, *b), std::vector<std::string>{});
}

TEST_F(TrainerTest, TheSeedDecidesEverything) {
  Train(Options("a", 3, 5));
  Train(Options("b", 3, 5));
  Train(Options("c", 3, 6));
  auto a = LoadModel(dir_.File("a/model.h5"));
  auto b = LoadModel(dir_.File("b/model.h5"));
  auto c = LoadModel(dir_.File("c/model.h5"));
  ASSERT_TRUE(a && b && c);
  EXPECT_EQ(DifferentTensors(*a, *b), std::vector<std::string>{});
  EXPECT_EQ(a->Hash(), b->Hash());
  EXPECT_NE(a->Hash(), c->Hash());
  EXPECT_GT(DifferentTensors(*a, *c).size(), 10u);
}

TEST_F(TrainerTest, InitFromCopiesTheWeightsAndStatistics) {
  Train(Options("source", 2, 3));
  TrainTokenizerOptions o = Options("copy", 0, 9);
  o.init_from = dir_.File("source/model.h5");
  Train(o);
  auto source = LoadModel(dir_.File("source/model.h5"));
  auto copy = LoadModel(dir_.File("copy/model.h5"));
  ASSERT_TRUE(source && copy);
  EXPECT_EQ(DifferentTensors(*source, *copy), std::vector<std::string>{});
  EXPECT_EQ(FeatureStatsToYaml(copy->stats()), FeatureStatsToYaml(source->stats()));
  // ... and training goes on from there.
  TrainTokenizerOptions more = Options("more", 2, 9);
  more.init_from = dir_.File("source/model.h5");
  Train(more);
  auto trained = LoadModel(dir_.File("more/model.h5"));
  ASSERT_TRUE(trained);
  EXPECT_FALSE(DifferentTensors(*source, *trained).empty());
}

TEST_F(TrainerTest, HalfModelsAndVaeBottlenecks) {
  TrainTokenizerOptions half = Options("half", 2);
  half.half_model = true;
  Train(half);
  auto reader = tokenizer::Hdf5Reader::Open(half.out_dir + "/model.h5");
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->ReadTensor("network/head/0/weight")->scalar_type(), torch::kHalf);
  EXPECT_TRUE(LoadModel(half.out_dir + "/model.h5"));

  TrainTokenizerOptions vae = Options("vae", 3);
  std::string yaml = testing_support::ReadText(TinyConfigPath());
  ASSERT_NE(yaml.find("kind: rvq"), std::string::npos);
  yaml.replace(yaml.find("kind: rvq"), 9, "kind: vae");
  vae.config = dir_.File("vae.yaml");
  testing_support::WriteText(vae.config, yaml);
  const std::string log = Train(vae);
  for (const auto& [step, loss] : LoggedLosses(log)) EXPECT_TRUE(std::isfinite(loss)) << step;
  auto model = LoadModel(vae.out_dir + "/model.h5");
  ASSERT_TRUE(model);
  EXPECT_EQ(model->config().bottleneck.kind, "vae");
}

TEST_F(TrainerTest, ValidatesOnTheManifestsTestSplit) {
  WriteManifestWithATestClip();
  TrainTokenizerOptions o = Options("run", 5);
  o.corpus.folder.clear();
  o.corpus.manifest = dir_.File("data/manifest.jsonl");
  o.validation_split = "test";
  const std::string log = Train(o);
  EXPECT_TRUE(Contains(log, "2 training clips on 3 rigs, 1 validation clips")) << log;
  // validate_every 5 in the tiny config
  EXPECT_TRUE(Contains(log, "validate step 5 loss ")) << log;
  EXPECT_TRUE(Contains(log, "(1 test windows, facing frame)")) << log;
}

// Retargeting augmentation: sub-batches decoded onto rig variants train, validation logs the
// JP on the variants, and a resumed run still equals an uninterrupted one.
// train.weight_average: the model file holds the average, the checkpoint the raw weights and
// the average, and a resumed run writes the same model as an uninterrupted one.
TEST_F(TrainerTest, AWeightAveragedRunShipsTheAverageAndResumesExactly) {
  WriteManifestWithATestClip();
  const std::string config = ConfigWith("average.yaml", "  weight_average: 0.6\n");
  auto options = [&](const std::string& out) { return ManifestRun(out, config); };
  const std::string straight = Train(options("straight"));
  EXPECT_TRUE(Contains(straight, "validate step 5 loss ")) << straight;
  EXPECT_TRUE(Contains(straight, "facing frame, weight average)")) << straight;
  auto model = LoadModel(dir_.File("straight/model.h5"));
  ASSERT_TRUE(model);
  EXPECT_EQ(model->config().train.weight_average, 0.6);
  auto reader = tokenizer::Hdf5Reader::Open(dir_.File("straight/model.h5"));
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->ReadString("", "weight_average").value(), "0.6");
  tokenizer::TrainingState state;
  auto raw = tokenizer::LoadTokenizerModel(dir_.File("straight/checkpoint.h5"), &state);
  ASSERT_TRUE(raw.ok()) << raw.status().message();
  // The model's parameters are the checkpoint's average, not its raw weights; the buffers (the
  // codebooks) are the raw run's.
  const auto raw_params = (*raw)->network->named_parameters();
  int differ = 0;
  for (const auto& p : model->network->named_parameters()) {
    std::string key = p.key();
    std::replace(key.begin(), key.end(), '.', '/');
    ASSERT_TRUE(state.tensors.count("average/" + key)) << key;
    EXPECT_TRUE(torch::equal(state.tensors.at("average/" + key), p.value())) << key;
    differ += !torch::equal(raw_params[p.key()], p.value());
  }
  EXPECT_GT(differ, 10);
  const auto raw_buffers = (*raw)->network->named_buffers();
  for (const auto& b : model->network->named_buffers()) {
    EXPECT_TRUE(torch::equal(raw_buffers[b.key()], b.value())) << b.key();
  }
  // Stopped after the first step, then resumed: the same average, so the same model.
  auto resumed = StoppedAfterOneStepThenResumed(options("resumed"));
  ASSERT_TRUE(resumed);
  EXPECT_EQ(DifferentTensors(*model, *resumed), std::vector<std::string>{});
}

TEST_F(TrainerTest, RigVariantsTrainAndValidateTheRetargetingLoss) {
  WriteManifestWithATestClip();
  const std::string config =
      ConfigWith("variants.yaml", "  rig_variants: 2\n  reference_variants: 1\n  retarget_share: 1.0\n");
  auto options = [&](const std::string& out) { return ManifestRun(out, config); };
  const std::string straight = Train(options("straight"));
  EXPECT_TRUE(Contains(straight, "rig variants: 2 shape and 1 reference-pose variants of each of 3 rigs"))
      << straight;
  EXPECT_TRUE(Contains(straight, "retarget share 1")) << straight;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(straight, m, std::regex(R"(validate step 5 retarget jp ([0-9.e+-]+)%h)")))
      << straight;
  EXPECT_GT(std::stod(m[1]), 0);
  const auto losses = LoggedLosses(straight);
  ASSERT_EQ(losses.size(), 5u);
  for (const auto& l : losses) EXPECT_TRUE(std::isfinite(l.second));
  // the variants change the training: not the run without them
  TrainTokenizerOptions plain = options("plain");
  plain.config = TinyConfigPath();
  Train(plain);
  auto with = LoadModel(dir_.File("straight/model.h5"));
  auto without = LoadModel(dir_.File("plain/model.h5"));
  ASSERT_TRUE(with && without);
  EXPECT_NE(with->Hash(), without->Hash());
  // stopped after one step and resumed: the same model
  auto resumed = StoppedAfterOneStepThenResumed(options("resumed"));
  ASSERT_TRUE(resumed);
  EXPECT_EQ(DifferentTensors(*with, *resumed), std::vector<std::string>{});
}

// train.reference_share: sub-batches encoded and decoded on one reference-pose variant (a
// user's file's own reference), validated that way too; it changes the training.
TEST_F(TrainerTest, OwnReferenceShareTrainsOnReferenceVariants) {
  WriteManifestWithATestClip();
  const std::string base = "  rig_variants: 1\n  reference_variants: 2\n  retarget_share: 0.0\n";
  auto options = [&](const std::string& out, const std::string& extra) {
    return ManifestRun(out, ConfigWith(out + ".yaml", base + extra));
  };
  const std::string own = Train(options("own", "  reference_share: 1.0\n"));
  EXPECT_TRUE(Contains(own, "own-reference share 1")) << own;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(own, m, std::regex(R"(validate step 5 own-reference jp ([0-9.e+-]+)%h)")))
      << own;
  EXPECT_GT(std::stod(m[1]), 0);
  for (const auto& l : LoggedLosses(own)) EXPECT_TRUE(std::isfinite(l.second));
  Train(options("none", ""));
  auto with = LoadModel(dir_.File("own/model.h5"));
  auto without = LoadModel(dir_.File("none/model.h5"));
  ASSERT_TRUE(with && without);
  EXPECT_NE(with->Hash(), without->Hash());
  EXPECT_GT(DifferentTensors(*with, *without).size(), 0u);
}

TEST_F(TrainerTest, ErrorsNameWhatIsWrong) {
  std::ostringstream log;
  TrainTokenizerOptions o = Options("run", 2);
  o.config = dir_.File("missing.yaml");
  Status s = TrainTokenizer(o, log);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), o.config)) << s.message();

  o = Options("run", 2);
  o.config = ConfigWith("typo.yaml", "loss:\n  postion: 3\n");
  s = TrainTokenizer(o, log);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), "loss.postion")) << s.message();

  o = Options("run", 2);
  o.corpus.folder = dir_.File("empty");
  std::filesystem::create_directories(o.corpus.folder);
  s = TrainTokenizer(o, log);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), o.corpus.folder)) << s.message();

  o = Options("run", 2);
  o.init_from = dir_.File("no_model.h5");
  s = TrainTokenizer(o, log);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), o.init_from)) << s.message();

  // An output folder that cannot be made.
  testing_support::WriteText(dir_.File("file"), "x");
  o = Options("file/run", 2);
  s = TrainTokenizer(o, log);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), dir_.File("file/run"))) << s.message();
}

}  // namespace
}  // namespace anyrig::train
