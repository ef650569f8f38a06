// A generator model: config, the vocabulary of the tokenizer it was trained on (layers, codes,
// frame rate, down-sampling, that tokenizer's hash) and the networks; its HDF5 file, as strict
// as the tokenizer's (DESIGN.md section 7).
//
//   auto model = LoadGeneratorModel("models/generator.h5");
//   if (model->tokenizer_hash != codec->model_hash()) ...   // a pair that does not belong together
#pragma once

#include <torch/torch.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "generator/config.h"
#include "generator/network.h"
#include "skeleton/status.h"
#include "tokenizer/model.h"

namespace anyrig::generator {

constexpr int kGeneratorFormatVersion = 1;

struct TokenVocabulary {
  int layers = 6;
  int codebook_size = 512;
  int downsample = 4;
  double fps = 20;              // the tokenizer's model fps: tokens per second = fps / downsample
  std::string tokenizer_hash;   // tokenizer::TokenizerModel::Hash() of the paired tokenizer
};

class GeneratorModel {
 public:
  GeneratorModel(const GeneratorConfig& config, const TokenVocabulary& vocabulary, uint64_t seed);

  const GeneratorConfig& config() const { return config_; }
  const TokenVocabulary& vocabulary() const { return vocabulary_; }
  GeneratorNetwork network{nullptr};
  int64_t ParameterCount() const;

 private:
  GeneratorConfig config_;
  TokenVocabulary vocabulary_;
};

// Atomic write; `state` makes it a checkpoint (Adam moments, step); `half` stores float
// weights as float16 (models only).
Status SaveGeneratorModel(const std::string& path, const GeneratorModel& model,
                          const tokenizer::TrainingState* state = nullptr, bool half = false,
                          const std::map<std::string, std::string>& attributes = {});
// Strict: format, version, config, vocabulary, every tensor with its shape; errors name them.
Result<std::unique_ptr<GeneratorModel>> LoadGeneratorModel(const std::string& path,
                                                           tokenizer::TrainingState* state = nullptr);

// Ok when `a` and `b` have the same network (model section and token vocabulary; the train and
// sample sections may differ), so their weights can be averaged.
Status CheckSameGeneratorNetwork(const GeneratorModel& a, const GeneratorModel& b);
// `into` gets the mean of the parameters of `models` (each checked against it).
Status AverageGeneratorParameters(const std::vector<const GeneratorModel*>& models,
                                  GeneratorModel& into);

// $ANYRIG_GENERATOR if set, else <source>/models/generator.h5.
std::string DefaultGeneratorPath();

}  // namespace anyrig::generator
