#include "tokenizer/config.h"

#include <algorithm>
#include <vector>

#include "skeleton/file_io.h"
#include "tokenizer/config_fields.h"

namespace anyrig::tokenizer {
namespace {

// Every field of the config, by section: the one table parsing and printing share.
std::vector<ConfigField> Fields(TokenizerConfig& c) {
  ModelConfig& m = c.model;
  BottleneckConfig& b = c.bottleneck;
  DataConfig& d = c.data;
  LossConfig& l = c.loss;
  TrainConfig& t = c.train;
  return {
      {"", "name", &c.name},
      {"model", "width", &m.width},
      {"model", "heads", &m.heads},
      {"model", "ff_mult", &m.ff_mult},
      {"model", "encoder_blocks", &m.encoder_blocks},
      {"model", "decoder_blocks", &m.decoder_blocks},
      {"model", "sinusoid_freqs", &m.sinusoid_freqs},
      {"model", "text_dim", &m.text_dim},
      {"model", "max_frames", &m.max_frames},
      {"model", "spatial_transformer", &m.spatial_transformer},
      {"model", "gnn", &m.gnn},
      {"model", "temporal_transformer", &m.temporal_transformer},
      {"model", "modulation", &m.modulation},
      {"model", "text", &m.text},
      {"bottleneck", "kind", &b.kind},
      {"bottleneck", "latent_dim", &b.latent_dim},
      {"bottleneck", "downsample", &b.downsample},
      {"bottleneck", "layers", &b.layers},
      {"bottleneck", "codebook_size", &b.codebook_size},
      {"bottleneck", "ema_decay", &b.ema_decay},
      {"bottleneck", "commitment", &b.commitment},
      {"bottleneck", "dead_code_steps", &b.dead_code_steps},
      {"bottleneck", "quantizer_dropout", &b.quantizer_dropout},
      {"bottleneck", "vae_dim", &b.vae_dim},
      {"bottleneck", "kl_weight", &b.kl_weight},
      {"data", "fps", &d.fps},
      {"data", "window", &d.window},
      {"data", "overlap", &d.overlap},
      {"data", "min_frames", &d.min_frames},
      {"data", "contact_height", &d.contact_height},
      {"data", "contact_speed", &d.contact_speed},
      {"data", "creature_share", &d.creature_share},
      {"data", "root_travel", &d.root_travel},
      {"data", "reference", &d.reference},
      {"loss", "rotation", &l.rotation},
      {"loss", "root", &l.root},
      {"loss", "translation", &l.translation},
      {"loss", "contact", &l.contact},
      {"loss", "position", &l.position},
      {"loss", "velocity", &l.velocity},
      {"loss", "foot_slide", &l.foot_slide},
      {"loss", "ground", &l.ground},
      {"loss", "smooth", &l.smooth},
      {"train", "batch", &t.batch},
      {"train", "rigs_per_step", &t.rigs_per_step},
      {"train", "steps", &t.steps},
      {"train", "lr", &t.lr},
      {"train", "warmup_steps", &t.warmup_steps},
      {"train", "decay_per_1000", &t.decay_per_1000},
      {"train", "min_lr_ratio", &t.min_lr_ratio},
      {"train", "grad_clip", &t.grad_clip},
      {"train", "adam_beta1", &t.adam_beta1},
      {"train", "adam_beta2", &t.adam_beta2},
      {"train", "validate_every", &t.validate_every},
      {"train", "checkpoint_minutes", &t.checkpoint_minutes},
      {"train", "log_every", &t.log_every},
      {"train", "rig_variants", &t.rig_variants},
      {"train", "retarget_share", &t.retarget_share},
      {"train", "reference_variants", &t.reference_variants},
      {"train", "reference_share", &t.reference_share},
      {"train", "weight_average", &t.weight_average},
  };
}

}  // namespace

Status TokenizerConfig::Validate() const {
  auto err = [](const std::string& key, const std::string& what) {
    return Status::Error(key + ": " + what);
  };
  if (model.width < 8 || model.width % 2 != 0) {
    return err("model.width", "must be even and at least 8 (sinusoidal positions pair up)");
  }
  if (model.heads < 1 || model.width % model.heads != 0) {
    return err("model.heads", "must divide model.width (" + std::to_string(model.width) + ")");
  }
  if (model.ff_mult < 1) return err("model.ff_mult", "must be at least 1");
  if (data.reference != "profile" && data.reference != "standing") {
    return err("data.reference", "must be profile or standing, got '" + data.reference + "'");
  }
  if (model.encoder_blocks < 0 || model.decoder_blocks < 0) {
    return err("model.encoder_blocks", "block counts must be >= 0");
  }
  if (model.sinusoid_freqs < 1 || model.sinusoid_freqs > 16) {
    return err("model.sinusoid_freqs", "must be in [1, 16]");
  }
  if (model.text_dim < 1) return err("model.text_dim", "must be positive");
  if (model.max_frames < data.window) return err("model.max_frames", "must be >= data.window");
  if (bottleneck.kind != "rvq" && bottleneck.kind != "vae") {
    return err("bottleneck.kind", "must be rvq or vae, got '" + bottleneck.kind + "'");
  }
  const int ds = bottleneck.downsample;
  if (ds != 1 && ds != 2 && ds != 4 && ds != 8) return err("bottleneck.downsample", "1, 2, 4 or 8");
  if (bottleneck.latent_dim < 1) return err("bottleneck.latent_dim", "must be positive");
  if (bottleneck.layers < 1 || bottleneck.layers > 16) return err("bottleneck.layers", "in [1, 16]");
  if (bottleneck.codebook_size < 2) return err("bottleneck.codebook_size", "must be >= 2");
  if (!(bottleneck.ema_decay > 0 && bottleneck.ema_decay < 1)) {
    return err("bottleneck.ema_decay", "must be in (0, 1)");
  }
  if (!(bottleneck.quantizer_dropout >= 0 && bottleneck.quantizer_dropout <= 1)) {
    return err("bottleneck.quantizer_dropout", "must be in [0, 1]");
  }
  if (bottleneck.dead_code_steps < 1) return err("bottleneck.dead_code_steps", "must be >= 1");
  if (bottleneck.vae_dim < 1) return err("bottleneck.vae_dim", "must be positive");
  if (!(data.fps > 0 && data.fps <= 240)) return err("data.fps", "must be in (0, 240]");
  if (data.window < 8 || data.window % ds != 0) {
    return err("data.window", "must be >= 8 and a multiple of bottleneck.downsample");
  }
  if (data.overlap < 0 || data.overlap * 2 > data.window || data.overlap % ds != 0) {
    return err("data.overlap", "must be in [0, window / 2] and a multiple of bottleneck.downsample");
  }
  if (data.min_frames < ds || data.min_frames > data.window) {
    return err("data.min_frames", "must be in [downsample, window]");
  }
  if (!(data.creature_share >= 0 && data.creature_share <= 1)) {
    return err("data.creature_share", "must be in [0, 1]");
  }
  if (train.batch < 1) return err("train.batch", "must be positive");
  if (train.rigs_per_step < 1 || train.rigs_per_step > train.batch) {
    return err("train.rigs_per_step", "must be in [1, train.batch]");
  }
  if (train.steps < 0) return err("train.steps", "must be >= 0");
  if (!(train.lr > 0)) return err("train.lr", "must be positive");
  if (train.validate_every < 1) return err("train.validate_every", "must be positive");
  if (train.log_every < 1) return err("train.log_every", "must be positive");
  if (train.rig_variants < 0 || train.rig_variants > 64) {
    return err("train.rig_variants", "must be in [0, 64]");
  }
  if (!(train.retarget_share >= 0 && train.retarget_share <= 1)) {
    return err("train.retarget_share", "must be in [0, 1]");
  }
  if (train.reference_variants < 0 || train.reference_variants > 64) {
    return err("train.reference_variants", "must be in [0, 64]");
  }
  if (!(train.reference_share >= 0 && train.reference_share <= 1)) {
    return err("train.reference_share", "must be in [0, 1]");
  }
  if (!(train.weight_average >= 0 && train.weight_average < 1)) {
    return err("train.weight_average", "must be in [0, 1) (0: no weight average)");
  }
  return Status::Ok();
}

Result<TokenizerConfig> ParseTokenizerConfig(const std::string& yaml, const std::string& source) {
  TokenizerConfig config;
  Status s = ParseConfigFields(yaml, source, Fields(config));
  if (!s.ok()) return s;
  Status valid = config.Validate();
  if (!valid.ok()) return valid.WithPrefix(source);
  return config;
}

Result<TokenizerConfig> LoadTokenizerConfig(const std::string& path) {
  Result<std::string> text = ReadWholeFile(path);
  if (!text.ok()) return text.status();
  return ParseTokenizerConfig(*text, path);
}

std::string TokenizerConfigToYaml(const TokenizerConfig& config) {
  TokenizerConfig copy = config;
  std::vector<ConfigField> fields = Fields(copy);
  // The text is part of a model's hash (TokenizerModel::Hash), which generator files record:
  // keys added later are left out at their defaults, so every earlier model keeps its hash.
  const TrainConfig defaults;
  fields.erase(std::remove_if(fields.begin(), fields.end(), [&](const ConfigField& f) {
                 return (f.key == "rig_variants" && copy.train.rig_variants == defaults.rig_variants) ||
                        (f.key == "retarget_share" &&
                         copy.train.retarget_share == defaults.retarget_share) ||
                        (f.key == "reference_variants" &&
                         copy.train.reference_variants == defaults.reference_variants) ||
                        (f.key == "reference_share" &&
                         copy.train.reference_share == defaults.reference_share) ||
                        (f.key == "weight_average" &&
                         copy.train.weight_average == defaults.weight_average) ||
                        (f.key == "reference" && copy.data.reference == DataConfig().reference);
               }),
               fields.end());
  return ConfigFieldsToYaml(fields);
}

}  // namespace anyrig::tokenizer
