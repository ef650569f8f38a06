// Fine-tuning on a new rig (anyrig finetune): which parts of a model are kept, which clips are
// held out, whether the new rig's motion lies inside the pre-trained statistics, and the
// before/after score on the held-out clips. The training itself is the one loop of
// train/trainer.h and train/generator_trainer.h.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "skeleton/feature_stats.h"
#include "skeleton/status.h"
#include "train/corpus.h"

namespace anyrig::text {
class SentenceEncoder;
}

namespace anyrig::train {

// The part a parameter belongs to. Tokenizer: encoder, modulation (the semantic-aware
// modulation of encoder and decoder), codebooks, decoder. Generator: masked_transformer,
// residual_transformer, rig_encoder, text_projection, length_estimator.
std::string TokenizerPart(const std::string& parameter);
std::string GeneratorPart(const std::string& parameter);
const std::vector<std::string>& TokenizerParts();
const std::vector<std::string>& GeneratorParts();

// The parameters left to train after freezing `freeze` (part names); frozen ones get
// requires_grad false. An unknown part, or freezing everything, is an error naming them.
Result<torch::OrderedDict<std::string, torch::Tensor>> TrainableParameters(
    const torch::OrderedDict<std::string, torch::Tensor>& parameters,
    const std::vector<std::string>& freeze, bool generator);

// Marks every `every`-th clip of each rig (in file order; the last one when a rig has fewer
// than `every` but at least two clips) as split "heldout". Returns how many.
int HoldOutClips(Corpus* corpus, int every);

// Warnings for rigs whose motion features lie far outside `stats` (the pre-trained model's
// normalisation): per rig, the dynamic channel whose mean is most standard deviations away.
std::vector<std::string> StatisticsWarnings(const Corpus& corpus, const std::vector<int>& clips,
                                            const FeatureStats& stats, double limit = 4.0);

// Tokenizer reconstruction of clips read from their BVH files, averaged over the clips.
struct HeldOutScore {
  int clips = 0;
  double jr = 0, jp = 0, jp_local = 0;  // rad, % of height, % of height
};
Result<HeldOutScore> ScoreTokenizer(const std::string& model_path,
                                    const std::vector<std::string>& bvh_paths,
                                    text::SentenceEncoder* encoder,
                                    const std::string& profiles_dir);

}  // namespace anyrig::train
