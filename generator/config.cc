#include "generator/config.h"

#include <vector>

#include "skeleton/file_io.h"
#include "tokenizer/config_fields.h"

namespace anyrig::generator {
namespace {

using tokenizer::ConfigField;

std::vector<ConfigField> Fields(GeneratorConfig& c) {
  GeneratorNetworkConfig& m = c.model;
  GeneratorTrainConfig& t = c.train;
  GeneratorSampleConfig& s = c.sample;
  return {
      {"", "name", &c.name},
      {"model", "width", &m.width},
      {"model", "heads", &m.heads},
      {"model", "layers", &m.layers},
      {"model", "residual_layers", &m.residual_layers},
      {"model", "ff_mult", &m.ff_mult},
      {"model", "dropout", &m.dropout},
      {"model", "rig_width", &m.rig_width},
      {"model", "text_dim", &m.text_dim},
      {"model", "max_tokens", &m.max_tokens},
      {"train", "batch", &t.batch},
      {"train", "steps", &t.steps},
      {"train", "lr", &t.lr},
      {"train", "warmup_steps", &t.warmup_steps},
      {"train", "decay_per_1000", &t.decay_per_1000},
      {"train", "min_lr_ratio", &t.min_lr_ratio},
      {"train", "grad_clip", &t.grad_clip},
      {"train", "adam_beta1", &t.adam_beta1},
      {"train", "adam_beta2", &t.adam_beta2},
      {"train", "cond_drop", &t.cond_drop},
      {"train", "crop_tokens", &t.crop_tokens},
      {"train", "creature_share", &t.creature_share},
      {"train", "loop_seconds", &t.loop_seconds},
      {"train", "length_weight", &t.length_weight},
      {"train", "segments", &t.segments},
      {"train", "mirror", &t.mirror},
      {"train", "weight_average", &t.weight_average},
      {"train", "patience", &t.patience},
      {"train", "log_every", &t.log_every},
      {"train", "validate_every", &t.validate_every},
      {"train", "checkpoint_minutes", &t.checkpoint_minutes},
      {"sample", "steps", &s.steps},
      {"sample", "cfg", &s.cfg},
      {"sample", "temperature", &s.temperature},
      {"sample", "top_k", &s.top_k},
  };
}

}  // namespace

Status GeneratorConfig::Validate() const {
  auto err = [](const std::string& key, const std::string& what) {
    return Status::Error(key + ": " + what);
  };
  if (model.width < 8 || model.width % 2 != 0) return err("model.width", "must be even and >= 8");
  if (model.heads < 1 || model.width % model.heads != 0) {
    return err("model.heads", "must divide model.width (" + std::to_string(model.width) + ")");
  }
  if (model.layers < 1 || model.residual_layers < 1) {
    return err("model.layers", "both transformers need at least one block");
  }
  if (model.ff_mult < 1) return err("model.ff_mult", "must be >= 1");
  if (!(model.dropout >= 0 && model.dropout < 1)) return err("model.dropout", "must be in [0, 1)");
  if (model.rig_width < 1) return err("model.rig_width", "must be positive");
  if (model.text_dim < 1) return err("model.text_dim", "must be positive");
  if (model.max_tokens < 2) return err("model.max_tokens", "must be >= 2");
  if (train.batch < 1) return err("train.batch", "must be positive");
  if (train.steps < 0) return err("train.steps", "must be >= 0");
  if (!(train.lr > 0)) return err("train.lr", "must be positive");
  if (train.warmup_steps < 1) return err("train.warmup_steps", "must be >= 1");
  if (!(train.cond_drop >= 0 && train.cond_drop < 1)) return err("train.cond_drop", "in [0, 1)");
  if (train.crop_tokens < 2 || train.crop_tokens > model.max_tokens) {
    return err("train.crop_tokens", "must be in [2, model.max_tokens]");
  }
  if (!(train.creature_share >= 0 && train.creature_share <= 1)) {
    return err("train.creature_share", "must be in [0, 1]");
  }
  if (!(train.loop_seconds >= 0)) return err("train.loop_seconds", "must be >= 0");
  if (!(train.weight_average >= 0 && train.weight_average < 1)) {
    return err("train.weight_average", "must be in [0, 1) (0: no weight average)");
  }
  if (train.patience < 0) return err("train.patience", "must be >= 0 (0: no early stop)");
  if (train.log_every < 1 || train.validate_every < 1) {
    return err("train.log_every", "log_every and validate_every must be positive");
  }
  if (sample.steps < 1) return err("sample.steps", "must be >= 1");
  if (!(sample.cfg >= 0)) return err("sample.cfg", "must be >= 0");
  if (!(sample.temperature > 0)) return err("sample.temperature", "must be positive");
  if (!(sample.top_k >= 0 && sample.top_k < 1)) return err("sample.top_k", "must be in [0, 1)");
  return Status::Ok();
}

Result<GeneratorConfig> ParseGeneratorConfig(const std::string& yaml, const std::string& source) {
  GeneratorConfig config;
  Status s = tokenizer::ParseConfigFields(yaml, source, Fields(config));
  if (!s.ok()) return s;
  Status valid = config.Validate();
  if (!valid.ok()) return valid.WithPrefix(source);
  return config;
}

Result<GeneratorConfig> LoadGeneratorConfig(const std::string& path) {
  Result<std::string> text = ReadWholeFile(path);
  if (!text.ok()) return text.status();
  return ParseGeneratorConfig(*text, path);
}

std::string GeneratorConfigToYaml(const GeneratorConfig& config) {
  GeneratorConfig copy = config;
  return tokenizer::ConfigFieldsToYaml(Fields(copy));
}

}  // namespace anyrig::generator
