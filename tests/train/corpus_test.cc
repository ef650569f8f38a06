// The training corpus: example clips from a folder or a manifest, canonical and featurised at
// the model's fps, grouped by rig with real joint-description embeddings; the HDF5 cache; the
// rig tensors the network gets, which run through the network on every example rig.
#include "train/corpus.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>

#include "skeleton/bvh.h"
#include "skeleton/resample.h"
#include "tests/train/train_test_util.h"
#include "tokenizer/network.h"

namespace anyrig::train {
namespace {

using testing_support::CopyExamples;
using testing_support::Encoder;
using testing_support::ExampleCorpus;
using testing_support::ExampleRig;
using testing_support::ExampleStats;
using testing_support::ScopedTempDir;
using testing_support::TinyConfig;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

const char* const kExamples[] = {
    "fox_walk.bvh",   "human_accad_walk.bvh", "human_bandai_walk.bvh", "human_cmu_walk.bvh",
    "snake_walk.bvh", "spider_walk.bvh",      "trex_walk.bvh"};

TEST(CorpusTest, EveryExampleClipAtTheModelFps) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const Corpus& corpus = ExampleCorpus();
  ASSERT_EQ(corpus.clips.size(), 7u);
  EXPECT_EQ(corpus.rigs.size(), 7u);  // seven different rigs
  EXPECT_TRUE(corpus.skipped.empty());
  std::set<std::string> keys;
  for (size_t i = 0; i < corpus.clips.size(); ++i) {
    const CorpusClip& c = corpus.clips[i];
    EXPECT_EQ(c.file, kExamples[i]);  // sorted by name
    EXPECT_EQ(c.split, "train");
    EXPECT_EQ(c.family, "unknown");
    auto bvh = ReadBvhFile(ExampleRig(c.file));
    ASSERT_TRUE(bvh.ok());
    EXPECT_DOUBLE_EQ(c.source_fps, bvh->motion.fps);
    const int frames = ResampleMotion(bvh->motion, 20).value().num_frames;
    const CorpusRig& rig = corpus.rigs.at(c.rig);
    const int J = rig.skeleton.num_joints();
    ASSERT_EQ(c.features.sizes(), (std::vector<int64_t>{frames, J, kDynamicFeatureDim})) << c.file;
    EXPECT_EQ(c.features.scalar_type(), torch::kFloat);
    EXPECT_TRUE(torch::isfinite(c.features).all().item<bool>());
    EXPECT_LE(J, bvh->skeleton.num_joints());  // static ancestors folded away
    EXPECT_EQ(rig.descriptions.size(), static_cast<size_t>(J));
    EXPECT_EQ(rig.text.size(), static_cast<size_t>(J) * 512);
    EXPECT_EQ(rig.animated.size(), static_cast<size_t>(J));
    EXPECT_FALSE(rig.animated[0]);
    EXPECT_GT(rig.height, 0);  // in source units
    keys.insert(rig.key);
  }
  EXPECT_EQ(keys.size(), 7u);
}

TEST(CorpusTest, JointEmbeddingsComeFromTheirDescriptions) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const CorpusRig& rig =
      ExampleCorpus().rigs.at(testing_support::ClipIndex(ExampleCorpus(), "human_cmu_walk.bvh"));
  auto expected = Encoder()->Embed(rig.descriptions);
  ASSERT_TRUE(expected.ok());
  ASSERT_EQ(expected->size(), rig.text.size());
  double worst = 0;
  for (size_t i = 0; i < rig.text.size(); ++i) {
    worst = std::max(worst, static_cast<double>(std::abs((*expected)[i] - rig.text[i])));
  }
  EXPECT_LT(worst, 1e-6);
  // Left and right joints are described (and so embedded) differently.
  std::set<std::string> distinct(rig.descriptions.begin(), rig.descriptions.end());
  EXPECT_GT(distinct.size(), rig.descriptions.size() / 2);
}

TEST(CorpusTest, RigsOfTheCorpusRunThroughTheNetwork) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  torch::NoGradGuard no_grad;
  const Corpus& corpus = ExampleCorpus();
  tokenizer::TokenizerModel model(TinyConfig(), ExampleStats(), 0);
  model.network->eval();
  std::set<int> joint_counts;
  for (const CorpusClip& c : corpus.clips) {
    const tokenizer::RigTensors rig =
        testing_support::CorpusRigTensors(corpus, c.rig, ExampleStats());
    const int64_t J = rig.num_joints;
    joint_counts.insert(static_cast<int>(J));
    EXPECT_EQ(rig.static_input.sizes(), (std::vector<int64_t>{J, 6}));
    EXPECT_EQ(rig.text.sizes(), (std::vector<int64_t>{J, 512}));
    EXPECT_EQ(rig.edge_source.numel(), 2 * (J - 1));
    const torch::Tensor x = model.NormalizeInput(c.features.narrow(0, 0, 16).unsqueeze(0), rig);
    const tokenizer::EncodeResult enc = model.network->Encode(x, rig);
    EXPECT_EQ(enc.latent.sizes(), (std::vector<int64_t>{1, 4, 16})) << c.file;
    const torch::Tensor y = model.network->Decode(enc.latent, rig);
    EXPECT_EQ(y.sizes(), (std::vector<int64_t>{1, 16, J, 14})) << c.file;
    EXPECT_TRUE(torch::isfinite(y).all().item<bool>()) << c.file;
  }
  EXPECT_GE(joint_counts.size(), 5u);
}

TEST(CorpusTest, StatisticsCountWhatEachChannelSees) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  const Corpus& corpus = ExampleCorpus();
  double joint_frames = 0, frames = 0, animated_frames = 0, joints = 0;
  for (const CorpusClip& c : corpus.clips) {
    const CorpusRig& rig = corpus.rigs[c.rig];
    joint_frames += c.features.size(0) * c.features.size(1);
    frames += c.features.size(0);
    for (bool a : rig.animated) animated_frames += a ? c.features.size(0) : 0;
  }
  for (const CorpusRig& r : corpus.rigs) joints += r.skeleton.num_joints();
  const FeatureStats& s = ExampleStats();
  EXPECT_EQ(s.dynamic_count[kFeatureQ], joint_frames);
  EXPECT_EQ(s.dynamic_count[kFeatureX + 1], joint_frames);
  EXPECT_EQ(s.dynamic_count[kFeatureR + 3], frames);  // r: roots only
  EXPECT_EQ(s.dynamic_count[kFeatureT], animated_frames);
  EXPECT_EQ(s.static_count[0], joints);
  for (int c = 0; c < kDynamicFeatureDim; ++c) EXPECT_GE(s.dynamic_std[c], s.std_floor) << c;
  // A subset of the clips gives other statistics.
  auto one = ComputeCorpusStats(corpus, {0});
  ASSERT_TRUE(one.ok());
  EXPECT_LT(one->dynamic_count[kFeatureQ], joint_frames);
}

TEST(CorpusTest, ManifestSplitsCaptionsAndSpecies) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  ScopedTempDir dir;
  CopyExamples(dir.File("clips"), {"fox_walk.bvh", "snake_walk.bvh", "trex_walk.bvh"});
  testing_support::WriteText(
      dir.File("manifest.jsonl"),
      R"({"file": "clips/fox_walk.bvh", "species": "fox", "family": "quadruped", "split": "train", "captions": ["a fox walks", "trotting"]})"
      "\n"
      R"({"file": "clips/snake_walk.bvh", "species": "snake", "family": "limbless", "split": "test", "captions": ["a snake slithers"]})"
      "\n"
      R"({"file": "clips/trex_walk.bvh", "species": "trex", "family": "biped", "split": "zeroshot", "captions": []})"
      "\n");
  CorpusOptions o;
  o.manifest = dir.File("manifest.jsonl");
  o.verbose = false;
  auto train = LoadCorpus(o, TinyConfig().data, Encoder());
  ASSERT_TRUE(train.ok()) << train.status().message();
  ASSERT_EQ(train->clips.size(), 1u);
  EXPECT_EQ(train->clips[0].file, "clips/fox_walk.bvh");
  EXPECT_EQ(train->clips[0].species, "fox");
  EXPECT_EQ(train->clips[0].family, "quadruped");
  EXPECT_EQ(train->clips[0].captions, (std::vector<std::string>{"a fox walks", "trotting"}));
  EXPECT_EQ(train->rigs[0].species, "fox");
  EXPECT_FALSE(train->rigs[0].human());
  o.splits = {"train", "test"};
  auto both = LoadCorpus(o, TinyConfig().data, Encoder());
  ASSERT_TRUE(both.ok()) << both.status().message();
  ASSERT_EQ(both->clips.size(), 2u);
  EXPECT_EQ(both->clips[1].split, "test");
  o.splits = {"validation"};
  auto none = LoadCorpus(o, TinyConfig().data, Encoder());
  ASSERT_FALSE(none.ok());
  EXPECT_TRUE(Contains(none.status().message(), o.manifest)) << none.status().message();
}

TEST(CorpusTest, FoldersReadCaptionsAbsolutePathsAndDescriptionOverrides) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  ScopedTempDir dir;
  CopyExamples(dir.File("clips"), {"fox_walk.bvh", "snake_walk.bvh", "trex_walk.bvh"});
  // captions: a .txt beside a clip and captions.jsonl (manifest lines) in the folder
  testing_support::WriteText(dir.File("clips/fox_walk.txt"), "a fox walks\r\n\nthe fox trots \n");
  testing_support::WriteText(dir.File("clips/captions.jsonl"),
                             R"({"file": "snake_walk.bvh", "captions": ["a snake slithers"]})" "\n");
  // the fox's descriptions, edited as `anyrig bvh describe -o` writes them
  testing_support::WriteText(dir.File("clips/fox_walk.joints.yaml"),
                             "joints:\n  Back: \"the lower back of a small fox\"\n");
  CorpusOptions o;
  o.folder = dir.File("clips");
  o.verbose = false;
  auto corpus = LoadCorpus(o, TinyConfig().data, Encoder());
  ASSERT_TRUE(corpus.ok()) << corpus.status().message();
  ASSERT_EQ(corpus->clips.size(), 3u);
  EXPECT_EQ(corpus->clips[0].file, "fox_walk.bvh");
  EXPECT_EQ(corpus->clips[0].path, dir.File("clips/fox_walk.bvh"));
  EXPECT_EQ(corpus->clips[0].captions, (std::vector<std::string>{"a fox walks", "the fox trots"}));
  EXPECT_EQ(corpus->clips[1].captions, (std::vector<std::string>{"a snake slithers"}));
  EXPECT_TRUE(corpus->clips[2].captions.empty());
  const CorpusRig& fox = corpus->rigs[corpus->clips[0].rig];
  const auto& names = fox.skeleton.names;
  const size_t back = std::find(names.begin(), names.end(), "Back") - names.begin();
  ASSERT_LT(back, names.size());
  EXPECT_EQ(fox.descriptions[back], "the lower back of a small fox");
  EXPECT_NE(corpus->rigs[corpus->clips[1].rig].descriptions[1], "the lower back of a small fox");
  // a bad override names its file
  testing_support::WriteText(dir.File("clips/fox_walk.joints.yaml"), "joints:\n  NoSuchJoint: \"x\"\n");
  auto bad = LoadCorpus(o, TinyConfig().data, Encoder());
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(Contains(bad.status().message(), "fox_walk.joints.yaml")) << bad.status().message();
  // a manifest may name clips by absolute path
  testing_support::WriteText(dir.File("elsewhere.jsonl"),
                             R"({"file": ")" + dir.File("clips/trex_walk.bvh") + R"(", "split": "train"})" "\n");
  CorpusOptions m;
  m.manifest = dir.File("elsewhere.jsonl");
  m.verbose = false;
  auto absolute = LoadCorpus(m, TinyConfig().data, Encoder());
  ASSERT_TRUE(absolute.ok()) << absolute.status().message();
  EXPECT_EQ(absolute->clips[0].path, dir.File("clips/trex_walk.bvh"));
}

TEST(CorpusTest, ShortAndEmptyClipsAreSkippedWithAReason) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  ScopedTempDir dir;
  CopyExamples(dir.path(), {"snake_walk.bvh", "human_cmu_walk.bvh"});
  auto bvh = ReadBvhFile(ExampleRig("fox_walk.bvh"));
  ASSERT_TRUE(bvh.ok());
  Motion one = bvh->motion;
  one.num_frames = 1;
  one.rotations.resize(one.num_joints);
  one.translations.resize(one.num_joints);
  ASSERT_TRUE(WriteBvhFile(dir.File("one_frame.bvh"), bvh->skeleton, one).ok());
  tokenizer::DataConfig data = TinyConfig().data;
  data.min_frames = 20;  // the snake has 17 frames at 20 fps
  CorpusOptions o;
  o.folder = dir.path();
  o.verbose = false;
  auto corpus = LoadCorpus(o, data, Encoder());
  ASSERT_TRUE(corpus.ok()) << corpus.status().message();
  ASSERT_EQ(corpus->clips.size(), 1u);
  EXPECT_EQ(corpus->clips[0].file, "human_cmu_walk.bvh");
  ASSERT_EQ(corpus->skipped.size(), 2u);
  EXPECT_TRUE(Contains(corpus->skipped[0], "one_frame.bvh: fewer than 2 frames"))
      << corpus->skipped[0];
  EXPECT_TRUE(Contains(corpus->skipped[1], "snake_walk.bvh: 17 frames")) << corpus->skipped[1];
  EXPECT_TRUE(Contains(corpus->skipped[1], "data.min_frames")) << corpus->skipped[1];
}

TEST(CorpusTest, FolderErrorsNameTheFolderOrFile) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  ScopedTempDir dir;
  CorpusOptions o;
  o.verbose = false;
  o.folder = dir.File("missing");
  auto missing = LoadCorpus(o, TinyConfig().data, Encoder());
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(Contains(missing.status().message(), o.folder));
  o.folder = dir.path();
  auto empty = LoadCorpus(o, TinyConfig().data, Encoder());
  ASSERT_FALSE(empty.ok());
  EXPECT_TRUE(Contains(empty.status().message(), "no .bvh file")) << empty.status().message();
  testing_support::WriteText(dir.File("broken.bvh"), "HIERARCHY\nROOT Hips\n{\n");
  auto broken = LoadCorpus(o, TinyConfig().data, Encoder());
  ASSERT_FALSE(broken.ok());
  EXPECT_TRUE(Contains(broken.status().message(), dir.File("broken.bvh")))
      << broken.status().message();
  // Only clips too short to use: an error, not an empty corpus.
  std::filesystem::remove(dir.File("broken.bvh"));
  CopyExamples(dir.path(), {"snake_walk.bvh"});
  tokenizer::DataConfig data = TinyConfig().data;
  data.window = 64;
  data.min_frames = 64;
  auto short_only = LoadCorpus(o, data, Encoder());
  ASSERT_FALSE(short_only.ok());
  EXPECT_TRUE(Contains(short_only.status().message(), "no usable clip"));
  // And no sentence encoder: an error, not a crash.
  auto no_encoder = LoadCorpus(o, TinyConfig().data, nullptr);
  ASSERT_FALSE(no_encoder.ok());
}

// The same corpus, loaded fresh or from the cache.
void ExpectSameCorpus(const Corpus& a, const Corpus& b) {
  ASSERT_EQ(a.clips.size(), b.clips.size());
  ASSERT_EQ(a.rigs.size(), b.rigs.size());
  for (size_t i = 0; i < a.clips.size(); ++i) {
    EXPECT_EQ(a.clips[i].file, b.clips[i].file);
    EXPECT_EQ(a.clips[i].rig, b.clips[i].rig);
    EXPECT_EQ(a.clips[i].split, b.clips[i].split);
    EXPECT_EQ(a.clips[i].captions, b.clips[i].captions);
    EXPECT_EQ(a.clips[i].source_fps, b.clips[i].source_fps);
    EXPECT_TRUE(torch::equal(a.clips[i].features, b.clips[i].features)) << a.clips[i].file;
  }
  for (size_t r = 0; r < a.rigs.size(); ++r) {
    const CorpusRig &x = a.rigs[r], &y = b.rigs[r];
    EXPECT_EQ(x.key, y.key);
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.family, y.family);
    EXPECT_EQ(x.skeleton.names, y.skeleton.names);
    EXPECT_EQ(x.skeleton.parents, y.skeleton.parents);
    ASSERT_EQ(x.skeleton.offsets.size(), y.skeleton.offsets.size());
    for (size_t j = 0; j < x.skeleton.offsets.size(); ++j) {
      EXPECT_EQ(x.skeleton.offsets[j], y.skeleton.offsets[j]) << x.name << " joint " << j;
    }
    ASSERT_EQ(x.skeleton.end_sites.size(), y.skeleton.end_sites.size()) << x.name;
    for (size_t e = 0; e < x.skeleton.end_sites.size(); ++e) {
      EXPECT_EQ(x.skeleton.end_sites[e].parent, y.skeleton.end_sites[e].parent);
      EXPECT_EQ(x.skeleton.end_sites[e].offset, y.skeleton.end_sites[e].offset) << x.name;
    }
    EXPECT_EQ(x.animated, y.animated);
    EXPECT_EQ(x.descriptions, y.descriptions);
    EXPECT_EQ(x.text, y.text);
    EXPECT_EQ(x.height, y.height);
    EXPECT_EQ(x.cm_per_unit, y.cm_per_unit);
    // What the network sees of the rig is identical.
    auto tx = pipeline::MakeRigTensors(x, ExampleStats(), 512),
         ty = pipeline::MakeRigTensors(y, ExampleStats(), 512);
    ASSERT_TRUE(tx.ok() && ty.ok());
    EXPECT_TRUE(torch::equal(tx->static_input, ty->static_input)) << x.name;
    EXPECT_TRUE(torch::equal(tx->edge_features, ty->edge_features)) << x.name;
    EXPECT_TRUE(torch::equal(tx->offsets, ty->offsets)) << x.name;
    EXPECT_TRUE(torch::equal(tx->animated, ty->animated)) << x.name;
  }
}

TEST(CorpusTest, TheCacheGivesBackTheSameCorpus) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  ScopedTempDir dir;
  CopyExamples(dir.File("clips"), {"fox_walk.bvh", "human_accad_walk.bvh", "spider_walk.bvh"});
  CorpusOptions o;
  o.folder = dir.File("clips");
  o.cache = dir.File("corpus.h5");
  o.verbose = true;
  ::testing::internal::CaptureStderr();
  auto fresh = LoadCorpus(o, TinyConfig().data, Encoder());
  const std::string first = ::testing::internal::GetCapturedStderr();
  ASSERT_TRUE(fresh.ok()) << fresh.status().message();
  ASSERT_TRUE(std::filesystem::exists(o.cache));
  EXPECT_FALSE(Contains(first, "from the cache")) << first;
  ::testing::internal::CaptureStderr();
  auto cached = LoadCorpus(o, TinyConfig().data, Encoder());
  const std::string second = ::testing::internal::GetCapturedStderr();
  ASSERT_TRUE(cached.ok()) << cached.status().message();
  EXPECT_TRUE(Contains(second, "from the cache")) << second;
  ExpectSameCorpus(*fresh, *cached);
  // Other data settings: the cache does not apply and is rebuilt.
  tokenizer::DataConfig other = TinyConfig().data;
  other.fps = 30;
  ::testing::internal::CaptureStderr();
  auto at30 = LoadCorpus(o, other, Encoder());
  const std::string third = ::testing::internal::GetCapturedStderr();
  ASSERT_TRUE(at30.ok());
  EXPECT_FALSE(Contains(third, "from the cache")) << third;
  EXPECT_GT(at30->clips[1].frames(), fresh->clips[1].frames());
  // A damaged cache is rebuilt, not an error.
  testing_support::WriteText(o.cache, "garbage");
  auto rebuilt = LoadCorpus(o, TinyConfig().data, Encoder());
  ASSERT_TRUE(rebuilt.ok()) << rebuilt.status().message();
  ExpectSameCorpus(*fresh, *rebuilt);
}

// Regression test of a fixed bug (train/corpus.cc, CacheKey): a clip enters the cache key by name and file size only,
// so a BVH file edited in place to the same size (a value changed digit for digit) keeps
// being served from the stale cache.
TEST(CorpusTest, TheCacheNoticesAnEditedClip) {
  ANYRIG_REQUIRE_TEXT_ENCODER();
  ScopedTempDir dir;
  CopyExamples(dir.File("clips"), {"fox_walk.bvh"});
  CorpusOptions o;
  o.folder = dir.File("clips");
  o.cache = dir.File("corpus.h5");
  o.verbose = false;
  auto before = LoadCorpus(o, TinyConfig().data, Encoder());
  ASSERT_TRUE(before.ok()) << before.status().message();
  // The first digit of the last number of every frame line (a rotation of the last joint)
  // goes one up (9 down): the same number of characters.
  std::string text = testing_support::ReadText(dir.File("clips/fox_walk.bvh"));
  const size_t motion = text.find("Frame Time");
  ASSERT_NE(motion, std::string::npos);
  size_t line = text.find('\n', motion) + 1;
  int edited = 0;
  while (line < text.size()) {
    size_t end = text.find('\n', line);
    if (end == std::string::npos) end = text.size();
    size_t last = end;  // past the line's last non-space character
    while (last > line && std::isspace(static_cast<unsigned char>(text[last - 1]))) --last;
    if (last == line) break;
    size_t p = text.find_last_of(" \t", last - 1);
    p = p == std::string::npos || p < line ? line : p + 1;
    while (p < end && !std::isdigit(static_cast<unsigned char>(text[p]))) ++p;
    if (p < end) {
      text[p] = text[p] == '9' ? '8' : static_cast<char>(text[p] + 1);
      ++edited;
    }
    line = end + 1;
  }
  ASSERT_GT(edited, 10);
  const auto size = std::filesystem::file_size(dir.File("clips/fox_walk.bvh"));
  testing_support::WriteText(dir.File("clips/fox_walk.bvh"), text);
  ASSERT_EQ(std::filesystem::file_size(dir.File("clips/fox_walk.bvh")), size);
  CorpusOptions uncached = o;
  uncached.cache.clear();
  auto fresh = LoadCorpus(uncached, TinyConfig().data, Encoder());
  ASSERT_TRUE(fresh.ok()) << fresh.status().message();
  ASSERT_FALSE(torch::equal(before->clips[0].features, fresh->clips[0].features));
  auto after = LoadCorpus(o, TinyConfig().data, Encoder());
  ASSERT_TRUE(after.ok()) << after.status().message();
  EXPECT_TRUE(torch::equal(after->clips[0].features, fresh->clips[0].features))
      << "features of the edited clip came from the stale cache";
}

}  // namespace
}  // namespace anyrig::train
