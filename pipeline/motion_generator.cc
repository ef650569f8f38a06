#include "pipeline/motion_generator.h"

#include <chrono>
#include <cmath>

#include "skeleton/resample.h"
#include "text/sentence_encoder.h"

namespace anyrig::pipeline {
namespace {
using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}
}  // namespace

Result<std::unique_ptr<MotionGenerator>> MotionGenerator::Load(const std::string& path,
                                                               const MotionCodec* codec,
                                                               text::SentenceEncoder* encoder) {
  auto model = generator::LoadGeneratorModel(path);
  if (!model.ok()) return model.status();
  const generator::TokenVocabulary& v = (*model)->vocabulary();
  const tokenizer::TokenizerConfig& tc = codec->model().config();
  if (v.tokenizer_hash != codec->model_hash() || v.layers != tc.bottleneck.layers ||
      v.codebook_size != tc.bottleneck.codebook_size) {
    return Status::Error(path + ": this generator was trained on the tokens of another tokenizer "
                         "(hash " + v.tokenizer_hash + ", the tokenizer loaded is " +
                         codec->model_hash() + "); use the pair that belongs together");
  }
  return std::make_unique<MotionGenerator>(std::move(model).value(), codec, encoder);
}

MotionGenerator::MotionGenerator(std::unique_ptr<generator::GeneratorModel> model,
                                 const MotionCodec* codec, text::SentenceEncoder* encoder)
    : model_(std::move(model)), codec_(codec), encoder_(encoder) {}

Result<GeneratedMotion> MotionGenerator::Generate(const GenerateRequest& r,
                                                  const PreparedRig& rig) const {
  size_t first = r.text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return Status::Error("text: empty; say what the motion is");
  if (r.text.size() > kMaxTextLength) {
    return Status::Error("text: " + std::to_string(r.text.size()) + " characters; at most " +
                         std::to_string(kMaxTextLength));
  }
  if (!std::isfinite(r.seconds) || r.seconds > kMaxGenerateSeconds) {
    return Status::Error("seconds: must be in (0, 60]");
  }
  const generator::GeneratorConfig& cfg = model_->config();
  const generator::TokenVocabulary& v = model_->vocabulary();
  const double tokens_per_second = v.fps / v.downsample;
  GeneratedMotion out;
  auto t0 = Clock::now();
  auto embedding = encoder_->Embed({r.text});
  if (!embedding.ok()) return embedding.status().WithPrefix("text");
  const torch::Tensor text = torch::tensor(*embedding);
  out.embed_seconds = Since(t0);
  t0 = Clock::now();
  const int max_tokens =
      std::min(cfg.model.max_tokens, static_cast<int>(kMaxGenerateSeconds * tokens_per_second));
  // A length asked for is exact at the output's rate: round(seconds x fps) frames, from
  // round(seconds x tokens/s) tokens (a last output frame past their end holds their last).
  const double out_fps = r.fps > 0 ? r.fps : v.fps;
  const int out_frames =
      r.seconds > 0 ? std::max(2, static_cast<int>(std::lround(r.seconds * out_fps))) : -1;
  int length;
  if (r.seconds > 0) {
    length = std::clamp(static_cast<int>(std::lround(r.seconds * tokens_per_second)), 1, max_tokens);
  } else {
    length = generator::SampleLength(model_->network, text, rig.tensors, r.seed, 2, max_tokens);
  }
  generator::SampleOptions o;
  o.steps = r.steps > 0 ? r.steps : cfg.sample.steps;
  o.cfg = r.cfg >= 0 ? r.cfg : cfg.sample.cfg;
  o.temperature = r.temperature > 0 ? r.temperature : cfg.sample.temperature;
  o.top_k = cfg.sample.top_k;
  o.seed = r.seed;
  out.tokens = generator::SampleTokens(model_->network, text, rig.tensors, length, o);
  out.sample_seconds = Since(t0);
  t0 = Clock::now();
  const int frames = r.seconds > 0 ? std::min(CoveringFrames(out_frames, out_fps, v.fps),
                                              length * v.downsample)
                                   : length * v.downsample;
  auto motion = codec_->Detokenize(out.tokens, rig, out_fps, frames, out_frames);
  if (!motion.ok()) return motion.status();
  out.motion = std::move(motion).value();
  out.decode_seconds = Since(t0);
  out.seconds = out_frames > 0 ? out_frames / out_fps : frames / v.fps;
  return out;
}

}  // namespace anyrig::pipeline
