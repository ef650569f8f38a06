// The project's text-motion evaluator (as behind HumanML3D's metrics): a motion encoder and a
// text encoder trained contrastively (symmetric InfoNCE) on the training clips' captions. The
// motion encoder reads the tokenizer's quantised latents (token ids -> codebook vectors), which
// are topology-agnostic, so it scores motion of every rig. From its embeddings:
// R-precision top-1/2/3 over pools of 32 (the true caption and 31 others), FID between real
// and generated motion embeddings, MM-Dist (motion to its own caption), diversity (random
// pairs) and multimodality (pairs of generations of one caption).
#pragma once

#include <torch/torch.h>

#include <memory>
#include <ostream>
#include <vector>

#include "generator/network.h"
#include "pipeline/motion_codec.h"
#include "train/generator_trainer.h"

namespace anyrig::train {

struct EvaluatorOptions {
  int width = 256;
  int embedding = 64;   // small: FID over ~100 test clips needs a well-conditioned covariance
  int steps = 1500;
  int batch = 64;
  double lr = 1e-3;
  double temperature = 0.1;
  int crop_tokens = 64;
  uint64_t seed = 0;
};

class TextMotionEvaluator {
 public:
  // Trains on the sequences of `corpus` whose split is "train" and that have captions.
  static std::unique_ptr<TextMotionEvaluator> Train(const TokenCorpus& corpus,
                                                    const pipeline::MotionCodec& codec,
                                                    const EvaluatorOptions& options,
                                                    std::ostream& log);
  // Unit-length embeddings [N, embedding] of token sequences ([T', Q] each) and of sentence
  // embeddings [N, 512].
  torch::Tensor EmbedMotion(const std::vector<torch::Tensor>& tokens);
  torch::Tensor EmbedText(const torch::Tensor& text);

 private:
  TextMotionEvaluator(const pipeline::MotionCodec& codec, const EvaluatorOptions& options);
  torch::Tensor Latents(const std::vector<torch::Tensor>& tokens, torch::Tensor* pad);
  const pipeline::MotionCodec& codec_;
  EvaluatorOptions options_;
  torch::nn::Sequential motion_in_{nullptr}, text_net_{nullptr};
  generator::TransformerStack motion_stack_{nullptr};
  torch::nn::Linear motion_out_{nullptr};
  std::vector<torch::Tensor> parameters_;
};

struct GenerationScores {
  double r1 = 0, r2 = 0, r3 = 0, fid = 0, mm_dist = 0, diversity = 0;
};

// Scores motions [N] against their captions' embeddings [N, 512]; `real` [M] gives the
// reference distribution of FID. Pools are drawn with `seed`.
GenerationScores ScoreMotions(TextMotionEvaluator& evaluator,
                              const std::vector<torch::Tensor>& motions, const torch::Tensor& text,
                              const std::vector<torch::Tensor>& real, uint64_t seed);

// Fréchet distance between the Gaussians of two sets of embeddings [N, D].
double FrechetDistance(const torch::Tensor& a, const torch::Tensor& b);

}  // namespace anyrig::train
