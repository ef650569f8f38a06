#include "pipeline/models.h"

#include "generator/model.h"

namespace anyrig::pipeline {

Result<Models> LoadModels(const std::string& tokenizer_path, const std::string& generator_path,
                          const std::string& profiles_dir) {
  Models m;
  auto encoder = text::SentenceEncoder::Load(text::DefaultWeightsPath());
  if (!encoder.ok()) return encoder.status().WithPrefix("sentence encoder");
  m.encoder = std::move(encoder).value();
  auto codec = MotionCodec::Load(tokenizer_path.empty() ? DefaultTokenizerPath() : tokenizer_path,
                                 m.encoder.get(), profiles_dir);
  if (!codec.ok()) return codec.status();
  m.codec = std::move(codec).value();
  auto gen = MotionGenerator::Load(
      generator_path.empty() ? generator::DefaultGeneratorPath() : generator_path, m.codec.get(),
      m.encoder.get());
  if (gen.ok()) {
    m.generator = std::move(gen).value();
  } else {
    m.generator_status = gen.status();
  }
  return m;
}

}  // namespace anyrig::pipeline
