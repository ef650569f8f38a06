// Tokenizer configuration: every size of the SATA network, its bottleneck, the data path it
// expects and the training recipe, in one struct that YAML maps onto (configs/tokenizer/*.yaml).
// Unknown keys are errors naming the dotted key path; the model file stores the YAML text.
#pragma once

#include <string>

#include "skeleton/status.h"

namespace anyrig::tokenizer {

struct ModelConfig {
  int width = 64;           // d: per-joint feature width in every block
  int heads = 4;            // attention heads (width must divide)
  int ff_mult = 2;          // MLP hidden = ff_mult * width
  int encoder_blocks = 3;   // spatio-temporal interleaved blocks before the max-pool
  int decoder_blocks = 3;   // ... after the broadcast
  int sinusoid_freqs = 8;   // frequencies of the coordinate encoding of [X_g; X_l]
  int text_dim = 512;       // sentence embedding size (X_t)
  int max_frames = 256;     // longest window the positional table covers
  // Ablation switches (the paper's table): each off removes that part.
  bool spatial_transformer = true;
  bool gnn = true;
  bool temporal_transformer = true;
  bool modulation = true;   // off: F = z_m (no FiLM, no gate)
  bool text = true;         // off: the condition uses z_s only
};

struct BottleneckConfig {
  std::string kind = "rvq";      // rvq | vae
  int latent_dim = 256;          // rvq: code vector size
  int downsample = 4;            // temporal down-sampling (1, 2, 4, 8: stride-2 convolutions)
  int layers = 6;                // residual quantizers
  int codebook_size = 512;       // codes per quantizer
  double ema_decay = 0.99;       // codebook EMA
  double commitment = 0.02;      // weight of ||z - sg(q)||^2
  int dead_code_steps = 32;      // a code unused for this many updates is reset to a residual
  double quantizer_dropout = 0.2;    // probability a step uses only the first n layers
  int vae_dim = 128;             // vae: latent size
  double kl_weight = 1e-4;       // vae: weight of the KL term
};

struct DataConfig {
  double fps = 20;             // clips are resampled to this rate
  int window = 64;             // frames per training / inference window
  int overlap = 16;            // inference: frames shared by neighbouring windows (blended)
  int min_frames = 16;         // shorter clips are skipped
  double contact_height = 0.1; // contact thresholds, fractions of the rig height (features.h)
  double contact_speed = 0.5;
  double creature_share = 0.5; // fraction of the sampled rigs that are not human
  bool root_travel = true;     // move the root of in-place creature loops (skeleton/root_travel.h)
  // Where each rig's reference pose comes from. "profile": the rig profile's (configs/rigs),
  // else rest or frame 0, as models before 0.3 were trained. "standing": derived from the
  // motion for every rig (DeriveStandingPose), profiles giving only the motion root, unit and
  // up axis: the way a user's rig arrives, so training meets what users bring.
  std::string reference = "profile";
};

struct LossConfig {
  double rotation = 1.0;   // q, normalised
  double root = 1.0;       // r, normalised
  double translation = 1.0;  // t on animated joints, normalised
  double contact = 0.5;    // c, normalised
  double position = 20.0;  // FK joint positions in the facing frame (rig heights)
  double velocity = 2.0;   // per-frame change of those positions (heights per second)
  double foot_slide = 1.0; // world speed of joints in contact (heights per second)
  double ground = 10.0;    // depth under the ground (heights)
  double smooth = 0.1;     // second difference of the normalised output
};

struct TrainConfig {
  int batch = 16;               // windows per step (global)
  int rigs_per_step = 4;        // sub-batches per step, one rig each
  int steps = 20000;
  double lr = 4e-4;
  int warmup_steps = 500;
  double decay_per_1000 = 0.9;  // exponential decay of the learning rate after warm-up
  double min_lr_ratio = 0.05;
  double grad_clip = 1.0;
  double adam_beta1 = 0.9;
  double adam_beta2 = 0.99;
  int validate_every = 500;     // steps
  int checkpoint_minutes = 5;
  int log_every = 20;
  // Retargeting augmentation (train/rig_variants.h): variants made of every training rig, and
  // the share of sub-batches encoded on one rig and decoded on a variant of it (or back).
  // With variants, validation also logs the retargeting JP onto them. 0: reconstruction only.
  int rig_variants = 0;
  double retarget_share = 0.5;
  // Reference-pose variants of every training rig besides them (train/rig_variants.h): the
  // same motion measured from a reference pose taken from a training frame.
  int reference_variants = 0;
  // Share of sub-batches encoded and decoded on one reference-pose variant of their rig (both
  // sides the same), drawn before the retarget share: a user's file arrives referenced to its
  // own standing pose, never to the pooled one training rigs get. 0: none.
  double reference_share = 0.0;
  // Decay per step of an exponential moving average of the weights (train/weight_average.h),
  // which the run's model file and its validation get; checkpoints keep both. 0: no average.
  double weight_average = 0.0;
};

struct TokenizerConfig {
  std::string name = "small";
  ModelConfig model;
  BottleneckConfig bottleneck;
  DataConfig data;
  LossConfig loss;
  TrainConfig train;

  // Checks sizes and choices; the message names the key ("model.heads: ...").
  Status Validate() const;
};

// Strict YAML: unknown or ill-typed keys are errors naming `source` and the dotted path.
Result<TokenizerConfig> ParseTokenizerConfig(const std::string& yaml, const std::string& source);
Result<TokenizerConfig> LoadTokenizerConfig(const std::string& path);
// YAML text that ParseTokenizerConfig reads back to the same config (what --dump-config prints).
std::string TokenizerConfigToYaml(const TokenizerConfig& config);

}  // namespace anyrig::tokenizer
