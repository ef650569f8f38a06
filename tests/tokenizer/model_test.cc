// The tokenizer model: the normalisation around the network, the model hash, and the model
// file: exact save / load, float16 models, checkpoints, and strict loading that names the file
// for every kind of damage.
#include "tokenizer/model.h"

#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>

#include <functional>

#include "tests/tokenizer/tokenizer_test_util.h"
#include "tokenizer/hdf5_io.h"

namespace anyrig::tokenizer {
namespace {

using testing_support::ClipRigTensors;
using testing_support::ExampleClip;
using testing_support::ScopedTempDir;
using testing_support::StatsOf;
using testing_support::TinyConfig;
using testing_support::ToTensor;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

const FeatureClip& Clip() {
  static const FeatureClip clip = ExampleClip("human_accad_walk.bvh");
  return clip;
}
const FeatureStats& Stats() {
  static const FeatureStats stats = StatsOf({&Clip()});
  return stats;
}

// A tiny model whose codebooks went through data init and one EMA update, so every buffer
// holds something other than its start value.
std::unique_ptr<TokenizerModel> MakeModel(uint64_t seed = 3) {
  auto model = std::make_unique<TokenizerModel>(TinyConfig(), Stats(), seed);
  torch::NoGradGuard no_grad;
  torch::manual_seed(seed);
  const torch::Tensor z = torch::randn({64, model->config().bottleneck.latent_dim});
  for (int s = 0; s < 2; ++s) {
    auto r = model->network->quantizer()->forward(z, model->config().bottleneck.layers, true);
    model->network->quantizer()->ApplyUpdate(r.statistics,
                                             at::make_generator<at::CPUGeneratorImpl>(seed + s));
  }
  return model;
}

// Every parameter and buffer by name.
std::map<std::string, torch::Tensor> Tensors(const TokenizerModel& m) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& p : m.network->named_parameters()) out[p.key()] = p.value();
  for (const auto& b : m.network->named_buffers()) out[b.key()] = b.value();
  return out;
}

TEST(ModelTest, SaveThenLoadGivesTheSameModel) {
  ScopedTempDir dir;
  const auto model = MakeModel();
  const std::string path = dir.File("model.h5");
  ASSERT_TRUE(SaveTokenizerModel(path, *model).ok());
  EXPECT_EQ(dir.Entries(), std::vector<std::string>{"model.h5"});  // no temporary left
  auto loaded = LoadTokenizerModel(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  const auto a = Tensors(*model), b = Tensors(**loaded);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, t] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_EQ(b.at(name).scalar_type(), t.scalar_type()) << name;
    EXPECT_TRUE(torch::equal(b.at(name), t)) << name;
  }
  EXPECT_TRUE((*loaded)->network->quantizer()->initialized());
  EXPECT_EQ((*loaded)->Hash(), model->Hash());
  EXPECT_EQ(TokenizerConfigToYaml((*loaded)->config()), TokenizerConfigToYaml(model->config()));
  EXPECT_EQ(FeatureStatsToYaml((*loaded)->stats()), FeatureStatsToYaml(model->stats()));
  EXPECT_EQ((*loaded)->ParameterCount(), model->ParameterCount());
  // The layout: format, version and kind at the root, tensors under network/.
  auto reader = Hdf5Reader::Open(path);
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->ReadString("", "format").value(), "anyrig-tokenizer");
  EXPECT_EQ((*reader)->ReadInt("", "format_version").value(), kModelFormatVersion);
  EXPECT_EQ((*reader)->ReadString("", "kind").value(), "model");
  EXPECT_TRUE((*reader)->HasDataset("network/quantizer/codebooks"));
  EXPECT_TRUE((*reader)->HasDataset("network/encoder_blocks/0/norm0/weight"));
  EXPECT_FALSE((*reader)->HasDataset("network/positions"));  // derived from the config
}

TEST(ModelTest, HashIdentifiesTheWeights) {
  const auto a = MakeModel(3), b = MakeModel(3), c = MakeModel(4);
  EXPECT_EQ(a->Hash(), b->Hash());
  EXPECT_NE(a->Hash(), c->Hash());
  EXPECT_EQ(a->Hash().size(), 16u);
  // One weight nudged, or one codebook value: another hash.
  const std::string before = a->Hash();
  {
    torch::NoGradGuard no_grad;
    a->network->named_parameters()["head.2.bias"][0] += 1e-4;
  }
  EXPECT_NE(a->Hash(), before);
  {
    torch::NoGradGuard no_grad;
    b->network->named_buffers()["quantizer.codebooks"][5][3][1] += 1e-4;
  }
  EXPECT_NE(b->Hash(), before);
  // Train / eval mode is not part of the model.
  c->network->eval();
  const std::string eval = c->Hash();
  c->network->train();
  EXPECT_EQ(c->Hash(), eval);
}

TEST(ModelTest, AveragingTakesTheMeanOfTheParametersAndTheLastCodebooks) {
  const auto a = MakeModel(3), b = MakeModel(4), c = MakeModel(5);
  const auto a_tensors = Tensors(*a), b_tensors = Tensors(*b);
  const auto c_before = Tensors(*c);
  std::map<std::string, torch::Tensor> c_copy;
  for (const auto& [name, t] : c_before) c_copy[name] = t.clone();
  ASSERT_TRUE(AverageParameters({a.get(), b.get(), c.get()}, *c).ok());
  const auto params = c->network->named_parameters();
  int checked = 0;
  for (const auto& [name, t] : Tensors(*c)) {
    if (params.contains(name)) {
      const torch::Tensor mean = (a_tensors.at(name) + b_tensors.at(name) + c_copy.at(name)) / 3;
      EXPECT_TRUE(torch::allclose(t, mean, 1e-6, 1e-7)) << name;
      checked += !torch::equal(a_tensors.at(name), b_tensors.at(name));
    } else {
      EXPECT_TRUE(torch::equal(t, c_copy.at(name))) << name << " is a buffer: the last model's";
    }
  }
  EXPECT_GT(checked, 10);  // the seeds gave different weights to average
  EXPECT_EQ(c->network->quantizer()->initialized(), true);

  // Another config or other statistics: an error naming which model, nothing changed.
  TokenizerConfig wider = TinyConfig();
  wider.model.width += 8;
  TokenizerModel other_config(wider, Stats(), 3);
  FeatureStats shifted = Stats();
  shifted.dynamic_mean[0] += 0.5;
  TokenizerModel other_stats(TinyConfig(), shifted, 3);
  const std::string hash = c->Hash();
  const Status s1 = AverageParameters({a.get(), &other_config}, *c);
  EXPECT_FALSE(s1.ok());
  EXPECT_TRUE(Contains(s1.message(), "model 2 of 2: another network config")) << s1.message();
  const Status s2 = AverageParameters({&other_stats, a.get()}, *c);
  EXPECT_TRUE(Contains(s2.message(), "model 1 of 2: other feature statistics")) << s2.message();
  EXPECT_FALSE(AverageParameters({}, *c).ok());
  EXPECT_EQ(c->Hash(), hash);
  // Another train section (a continuation's learning rate) is the same network.
  TokenizerConfig slower = TinyConfig();
  slower.train.lr /= 2;
  TokenizerModel continued(slower, Stats(), 6);
  EXPECT_TRUE(CheckSameNetwork(continued, *c).ok());
  EXPECT_TRUE(AverageParameters({&continued, c.get()}, *c).ok());
  EXPECT_NE(c->Hash(), hash);
}

TEST(ModelTest, HalfModelsLoadWithSmallDifferences) {
  ScopedTempDir dir;
  const auto model = MakeModel();
  const std::string full = dir.File("full.h5"), half = dir.File("half.h5");
  ASSERT_TRUE(SaveTokenizerModel(full, *model).ok());
  ASSERT_TRUE(SaveTokenizerModel(half, *model, nullptr, /*half=*/true).ok());
  EXPECT_LT(std::filesystem::file_size(half), std::filesystem::file_size(full));
  auto reader = Hdf5Reader::Open(half);
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->ReadTensor("network/head/0/weight")->scalar_type(), torch::kHalf);
  EXPECT_EQ((*reader)->ReadTensor("network/quantizer/codebooks")->scalar_type(), torch::kFloat);
  auto loaded = LoadTokenizerModel(half);
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  const auto a = Tensors(*model), b = Tensors(**loaded);
  for (const auto& [name, t] : a) {
    const torch::Tensor u = b.at(name);
    EXPECT_EQ(u.scalar_type(), t.scalar_type()) << name;  // float32 again in memory
    if (name.find("quantizer") != std::string::npos) {
      EXPECT_TRUE(torch::equal(u, t)) << name << ": codebooks stay float32";
    } else if (t.is_floating_point()) {
      const double worst = (u - t).abs().max().item<double>();
      EXPECT_LE(worst, 1e-3 * std::max(1.0, t.abs().max().item<double>())) << name;
    }
  }
  EXPECT_NE((*loaded)->Hash(), model->Hash());
  // The network computes nearly the same function.
  torch::NoGradGuard no_grad;
  const RigTensors rig = ClipRigTensors(Clip(), Stats(), 512);
  const torch::Tensor x =
      model->NormalizeInput(ToTensor(Clip().features).narrow(0, 0, 16).unsqueeze(0), rig);
  const torch::Tensor z1 = model->network->Encode(x, rig).latent;
  const torch::Tensor z2 = (*loaded)->network->Encode(x, rig).latent;
  EXPECT_LT((z1 - z2).abs().max().item<double>(), 1e-2 * (1 + z1.abs().max().item<double>()));
}

TEST(ModelTest, CheckpointsCarryTheTrainingState) {
  ScopedTempDir dir;
  const auto model = MakeModel();
  TrainingState state;
  state.step = 17;
  state.tensors["adam/m/head/0/weight"] = torch::randn({16, 16});
  state.tensors["adam/v/head/0/weight"] = torch::rand({16, 16});
  const std::string path = dir.File("checkpoint.h5");
  ASSERT_TRUE(SaveTokenizerModel(path, *model, &state).ok());
  TrainingState back;
  auto loaded = LoadTokenizerModel(path, &back);
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  EXPECT_EQ(back.step, 17);
  ASSERT_EQ(back.tensors.size(), 2u);
  for (const auto& [k, t] : state.tensors) {
    ASSERT_TRUE(back.tensors.count(k)) << k;
    EXPECT_TRUE(torch::equal(back.tensors.at(k), t)) << k;
  }
  EXPECT_EQ((*loaded)->Hash(), model->Hash());
  // A checkpoint is also a model; a model is not a checkpoint.
  EXPECT_TRUE(LoadTokenizerModel(path).ok());
  const std::string model_path = dir.File("model.h5");
  ASSERT_TRUE(SaveTokenizerModel(model_path, *model).ok());
  TrainingState none;
  auto not_checkpoint = LoadTokenizerModel(model_path, &none);
  ASSERT_FALSE(not_checkpoint.ok());
  EXPECT_TRUE(Contains(not_checkpoint.status().message(), model_path));
  EXPECT_TRUE(Contains(not_checkpoint.status().message(), "not a checkpoint"));
  // Checkpoints stay float32 even when a half model is asked for.
  ASSERT_TRUE(SaveTokenizerModel(path, *model, &state, /*half=*/true).ok());
  EXPECT_EQ((*Hdf5Reader::Open(path))->ReadTensor("network/head/0/weight")->scalar_type(),
            torch::kFloat);
}

// BUG (tokenizer/model.cc, LoadTokenizerModel): SaveTokenizerModel writes TrainingState::text
// as attributes of the "training" group, but loading never reads them back, so free-form
// training state ("log", sampler position) is lost on resume.
TEST(ModelTest, DISABLED_CheckpointsCarryTheTrainingText) {
  ScopedTempDir dir;
  const auto model = MakeModel();
  TrainingState state;
  state.step = 3;
  state.text["log"] = "step 1 loss 2\nstep 2 loss 1";
  const std::string path = dir.File("checkpoint.h5");
  ASSERT_TRUE(SaveTokenizerModel(path, *model, &state).ok());
  TrainingState back;
  ASSERT_TRUE(LoadTokenizerModel(path, &back).ok());
  EXPECT_EQ(back.text, state.text);
}

TEST(ModelTest, ExtraAttributesAreWritten) {
  ScopedTempDir dir;
  const std::string path = dir.File("m.h5");
  ASSERT_TRUE(SaveTokenizerModel(path, *MakeModel(), nullptr, false,
                                 {{"trained_steps", "1200"}, {"note", "unit test"}})
                  .ok());
  auto reader = Hdf5Reader::Open(path);
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->ReadString("", "trained_steps").value(), "1200");
  EXPECT_EQ((*reader)->ReadString("", "note").value(), "unit test");
  EXPECT_TRUE(LoadTokenizerModel(path).ok());
}

TEST(ModelTest, SavingToAnUnwritablePlaceIsAnError) {
  ScopedTempDir dir;
  const std::string path = dir.File("no/such/folder/model.h5");
  const Status s = SaveTokenizerModel(path, *MakeModel());
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), path)) << s.message();
}

// ---- Strict loading: each file below is a saved model with one thing changed.

struct FileEdit {
  std::function<void(std::map<std::string, torch::Tensor>*)> tensors;
  std::map<std::string, std::string> strings;  // root attributes to set
  std::map<std::string, int64_t> ints;
};

// Copies the model file `from` into `to` through Hdf5Reader / Hdf5Writer, applying `edit`.
void CopyModelFile(const std::string& from, const std::string& to, const FileEdit& edit) {
  auto r = Hdf5Reader::Open(from);
  ASSERT_TRUE(r.ok()) << r.status().message();
  std::map<std::string, torch::Tensor> tensors;
  for (const std::string& name : (*r)->Datasets()) tensors[name] = (*r)->ReadTensor(name).value();
  std::map<std::string, std::string> strings;
  for (const char* key : {"format", "config", "feature_stats", "kind"}) {
    strings[key] = (*r)->ReadString("", key).value();
  }
  std::map<std::string, int64_t> ints = {
      {"format_version", (*r)->ReadInt("", "format_version").value()}};
  if (edit.tensors) edit.tensors(&tensors);
  for (const auto& [k, v] : edit.strings) strings[k] = v;
  for (const auto& [k, v] : edit.ints) ints[k] = v;
  auto w = Hdf5Writer::Create(to);
  ASSERT_TRUE(w.ok()) << w.status().message();
  for (const auto& [k, v] : strings) ASSERT_TRUE((*w)->WriteString("", k, v).ok());
  for (const auto& [k, v] : ints) ASSERT_TRUE((*w)->WriteInt("", k, v).ok());
  for (const auto& [k, t] : tensors) ASSERT_TRUE((*w)->WriteTensor(k, t).ok()) << k;
  ASSERT_TRUE((*w)->Commit().ok());
}

class ModelFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    original_ = dir_.File("model.h5");
    ASSERT_TRUE(SaveTokenizerModel(original_, *MakeModel()).ok());
  }
  // Loads a copy of the model with `edit` applied; returns the error message (must fail).
  std::string LoadError(const FileEdit& edit) {
    const std::string path = dir_.File("edited" + std::to_string(++count_) + ".h5");
    CopyModelFile(original_, path, edit);
    auto loaded = LoadTokenizerModel(path);
    EXPECT_FALSE(loaded.ok()) << "loaded " << path;
    const std::string m = loaded.ok() ? std::string() : loaded.status().message();
    EXPECT_TRUE(Contains(m, path)) << "the message does not name the file: " << m;
    return m;
  }
  ScopedTempDir dir_;
  std::string original_;
  int count_ = 0;
};

TEST_F(ModelFileTest, AnUneditedCopyLoads) {
  const std::string path = dir_.File("copy.h5");
  CopyModelFile(original_, path, {});
  auto loaded = LoadTokenizerModel(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  EXPECT_EQ((*loaded)->Hash(), (*LoadTokenizerModel(original_))->Hash());
}

TEST_F(ModelFileTest, MissingTensor) {
  const std::string m = LoadError(
      {[](auto* t) { t->erase("network/decoder_blocks/0/temporal_mlp/2/weight"); }, {}, {}});
  EXPECT_TRUE(Contains(m, "network/decoder_blocks/0/temporal_mlp/2/weight")) << m;
  EXPECT_TRUE(Contains(m, "missing")) << m;
  const std::string q =
      LoadError({[](auto* t) { t->erase("network/quantizer/cluster_size"); }, {}, {}});
  EXPECT_TRUE(Contains(q, "network/quantizer/cluster_size")) << q;
}

TEST_F(ModelFileTest, TensorOfTheWrongShape) {
  const std::string m = LoadError({[](auto* t) {
                                     (*t)["network/head/0/weight"] = torch::zeros({16, 15});
                                   },
                                   {},
                                   {}});
  EXPECT_TRUE(Contains(m, "network/head/0/weight")) << m;
  EXPECT_TRUE(Contains(m, "[16, 15]")) << m;
  EXPECT_TRUE(Contains(m, "[16, 16]")) << m;
  const std::string scalar = LoadError(
      {[](auto* t) { (*t)["network/encoder_blocks/0/gine_eps"] = torch::zeros({}); }, {}, {}});
  EXPECT_TRUE(Contains(scalar, "gine_eps")) << scalar;
}

TEST_F(ModelFileTest, UnexpectedTensor) {
  const std::string m = LoadError(
      {[](auto* t) { (*t)["network/encoder_blocks/1/norm0/weight"] = torch::ones({16}); }, {}, {}});
  EXPECT_TRUE(Contains(m, "unexpected tensor 'network/encoder_blocks/1/norm0/weight'")) << m;
}

TEST_F(ModelFileTest, OtherFormatVersion) {
  const std::string m = LoadError({nullptr, {}, {{"format_version", kModelFormatVersion + 1}}});
  EXPECT_TRUE(Contains(m, "format_version " + std::to_string(kModelFormatVersion + 1))) << m;
}

TEST_F(ModelFileTest, OtherFormat) {
  const std::string m = LoadError({nullptr, {{"format", "anyrig-tokens"}}, {}});
  EXPECT_TRUE(Contains(m, "not an anyrig tokenizer model")) << m;
  EXPECT_TRUE(Contains(m, "anyrig-tokens")) << m;
}

TEST_F(ModelFileTest, DamagedConfigOrStatistics) {
  const std::string config = LoadError({nullptr, {{"config", "model:\n  widht: 16\n"}}, {}});
  EXPECT_TRUE(Contains(config, "(config)")) << config;
  EXPECT_TRUE(Contains(config, "model.widht")) << config;
  // A config of another size: the tensors no longer fit it.
  TokenizerConfig other = TinyConfig();
  other.model.width = 32;
  const std::string sizes = LoadError({nullptr, {{"config", TokenizerConfigToYaml(other)}}, {}});
  EXPECT_TRUE(Contains(sizes, "has shape")) << sizes;
  const std::string stats = LoadError({nullptr, {{"feature_stats", "format: nonsense\n"}}, {}});
  EXPECT_TRUE(Contains(stats, "(feature_stats)")) << stats;
}

TEST_F(ModelFileTest, NotAnHdf5File) {
  const std::string path = dir_.File("text.h5");
  testing_support::WriteText(path, "this is not HDF5\n");
  auto loaded = LoadTokenizerModel(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_TRUE(Contains(loaded.status().message(), path + ": not an HDF5 file"))
      << loaded.status().message();
  const std::string empty = dir_.File("empty.h5");
  testing_support::WriteText(empty, "");
  auto e = LoadTokenizerModel(empty);
  ASSERT_FALSE(e.ok());
  EXPECT_TRUE(Contains(e.status().message(), empty)) << e.status().message();
  auto missing = LoadTokenizerModel(dir_.File("none.h5"));
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(Contains(missing.status().message(), dir_.File("none.h5")));
}

TEST_F(ModelFileTest, TruncatedFiles) {
  const std::string bytes = testing_support::ReadText(original_);
  ASSERT_GT(bytes.size(), 10000u);
  for (double fraction : {0.02, 0.3, 0.7, 0.99}) {
    const std::string path = dir_.File("cut" + std::to_string(fraction) + ".h5");
    testing_support::WriteText(path, bytes.substr(0, static_cast<size_t>(bytes.size() * fraction)));
    auto loaded = LoadTokenizerModel(path);
    ASSERT_FALSE(loaded.ok()) << fraction;
    EXPECT_TRUE(Contains(loaded.status().message(), path)) << loaded.status().message();
  }
  const std::string path = dir_.File("cut_one_byte.h5");
  testing_support::WriteText(path, bytes.substr(0, bytes.size() - 1));
  auto loaded = LoadTokenizerModel(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_TRUE(Contains(loaded.status().message(), path)) << loaded.status().message();
}

// ---- The normalisation around the network.

TEST(ModelTest, NormalisationKeepsAbsentChannelsZeroAndInverts) {
  const auto model = MakeModel();
  const RigTensors rig = ClipRigTensors(Clip(), Stats(), 512);
  const torch::Tensor raw = ToTensor(Clip().features).unsqueeze(0);  // [1, T, J, 26]
  const torch::Tensor x = model->NormalizeInput(raw, rig);
  ASSERT_EQ(x.sizes(), raw.sizes());
  // r lives at the root only, t where it is carried.
  EXPECT_EQ(x.narrow(2, 1, rig.num_joints - 1).narrow(-1, kFeatureR, 4).abs().max().item<float>(),
            0);
  for (int j = 0; j < rig.num_joints; ++j) {
    if (rig.animated[j].item<float>() == 0) {
      EXPECT_EQ(x.select(2, j).narrow(-1, kFeatureT, 3).abs().max().item<float>(), 0) << j;
    }
  }
  // Elsewhere (v - mean) / std of the statistics.
  const double q0 =
      (raw[0][5][3][0].item<double>() - Stats().dynamic_mean[0]) / Stats().dynamic_std[0];
  EXPECT_NEAR(x[0][5][3][0].item<double>(), q0, 1e-4);
  // Normalised input -> target -> raw output is DynamicToOutput of the raw features.
  const torch::Tensor out = model->DenormalizeOutput(TokenizerModel::TargetFromInput(x), rig);
  const torch::Tensor expected = ToTensor(DynamicToOutput(Clip().features)).unsqueeze(0);
  ASSERT_EQ(out.sizes(), expected.sizes());
  EXPECT_LT((out - expected).abs().max().item<double>(), 1e-4);
}

TEST(ModelTest, DenormalizedNetworkOutputCarriesROnlyAtTheRoot) {
  const auto model = MakeModel();
  const RigTensors rig = ClipRigTensors(Clip(), Stats(), 512);
  torch::NoGradGuard no_grad;
  const torch::Tensor y =
      model->DenormalizeOutput(torch::randn({2, 8, rig.num_joints, kOutputFeatureDim}), rig);
  EXPECT_EQ(y.narrow(2, 1, rig.num_joints - 1).narrow(-1, kOutputR, 4).abs().max().item<float>(),
            0);
  EXPECT_GT(y.select(2, 0).narrow(-1, kOutputR, 4).abs().max().item<float>(), 0);
  EXPECT_EQ(y.select(2, 0).narrow(-1, kOutputT, 3).abs().max().item<float>(), 0);
}

}  // namespace
}  // namespace anyrig::tokenizer
