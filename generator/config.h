// The generator's config (DESIGN.md section 5): transformer sizes, the training recipe and the
// sampling defaults, as a strict YAML table (configs/generator/*.yaml). The token vocabulary
// (layers x codebook size) and the frame rate come from the tokenizer the model is paired with.
#pragma once

#include <string>

#include "skeleton/status.h"

namespace anyrig::generator {

struct GeneratorNetworkConfig {
  int width = 256;          // transformer width
  int heads = 4;
  int layers = 4;           // masked transformer blocks
  int residual_layers = 4;  // residual transformer blocks
  int ff_mult = 2;
  double dropout = 0.1;
  int rig_width = 128;      // per-joint width of the rig encoder before pooling
  int text_dim = 512;       // sentence embedding size
  int max_tokens = 320;     // longest sequence (the length estimator's classes): 64 s at 5 tokens/s
};

struct GeneratorTrainConfig {
  int batch = 64;
  int steps = 4000;
  double lr = 2e-4;
  int warmup_steps = 200;
  double decay_per_1000 = 0.8;
  double min_lr_ratio = 0.05;
  double grad_clip = 1.0;
  double adam_beta1 = 0.9, adam_beta2 = 0.99;
  double cond_drop = 0.1;       // text replaced by the null condition (classifier-free guidance)
  int crop_tokens = 64;         // training sequences are random crops of at most this length
  double creature_share = 0.5;  // fraction of samples from creature clips (species uniform)
  double loop_seconds = 4.0;    // creature loops are repeated to at least this length
  double length_weight = 0.5;   // weight of the length estimator's loss
  // Data (train/generator_trainer.h): the manifest's caption segments as clips of their own;
  // every training clip of a rig with left/right names also mirrored, its captions' sides
  // swapped.
  bool segments = true;
  bool mirror = false;
  // Decay per step of an exponential moving average of the weights (train/weight_average.h),
  // which validation and the run's model file get. 0: none.
  double weight_average = 0.0;
  // Early stop: after this many validations without a better held-out masked cross-entropy the
  // run stops; the run's model file then holds the best validated weights. 0: off.
  int patience = 0;
  int log_every = 50;
  int validate_every = 500;
  double checkpoint_minutes = 5;
};

struct GeneratorSampleConfig {
  int steps = 10;          // iterative decoding steps of the masked transformer
  double cfg = 4.0;        // guidance scale: uncond + cfg * (cond - uncond)
  double temperature = 1.0;
  double top_k = 0.9;      // keep the most likely (1 - top_k) fraction of the codes
};

struct GeneratorConfig {
  std::string name = "small";
  GeneratorNetworkConfig model;
  GeneratorTrainConfig train;
  GeneratorSampleConfig sample;

  // Errors name the dotted key.
  Status Validate() const;
};

Result<GeneratorConfig> ParseGeneratorConfig(const std::string& yaml, const std::string& source);
Result<GeneratorConfig> LoadGeneratorConfig(const std::string& path);
std::string GeneratorConfigToYaml(const GeneratorConfig& config);

}  // namespace anyrig::generator
