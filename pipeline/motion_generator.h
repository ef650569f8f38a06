// Text to motion on any rig, as `anyrig generate` runs it: embed the text, estimate the length
// (or take the seconds asked for), sample 6 layers of tokens with the generator, decode them
// with the paired tokenizer onto the rig.
//
//   auto gen = MotionGenerator::Load(DefaultGeneratorPath(), codec.get(), encoder.get());
//   auto rig = codec->PrepareRig("fox.bvh");
//   auto out = (*gen)->Generate("a fox gallops", *rig, {.seconds = 4, .seed = 1});
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>

#include "generator/model.h"
#include "generator/sampling.h"
#include "pipeline/motion_codec.h"
#include "skeleton/skeleton.h"
#include "skeleton/status.h"

namespace anyrig::text {
class SentenceEncoder;
}

namespace anyrig::pipeline {

constexpr double kMaxGenerateSeconds = 60;
constexpr size_t kMaxTextLength = 1000;  // characters

struct GenerateRequest {
  std::string text;
  double seconds = 0;      // <= 0: the length estimator decides
  uint64_t seed = 0;
  int steps = -1;          // -1: the model's sample.steps
  double cfg = -1;         // < 0: the model's sample.cfg
  double temperature = -1;
  double fps = 0;          // output rate; <= 0: the model's fps
};

struct GeneratedMotion {
  torch::Tensor tokens;    // [T', Q] int32
  Motion motion;           // on the rig's source skeleton at request.fps
  double seconds = 0;
  double embed_seconds = 0, sample_seconds = 0, decode_seconds = 0;  // wall time per stage
};

class MotionGenerator {
 public:
  // Errors when the generator was trained on another tokenizer than `codec`'s.
  static Result<std::unique_ptr<MotionGenerator>> Load(const std::string& generator_path,
                                                       const MotionCodec* codec,
                                                       text::SentenceEncoder* encoder);
  MotionGenerator(std::unique_ptr<generator::GeneratorModel> model, const MotionCodec* codec,
                  text::SentenceEncoder* encoder);

  const generator::GeneratorModel& model() const { return *model_; }
  // Errors: empty or too long text, seconds > 60, a rig without joints.
  Result<GeneratedMotion> Generate(const GenerateRequest& request, const PreparedRig& rig) const;

 private:
  std::unique_ptr<generator::GeneratorModel> model_;
  const MotionCodec* codec_;
  text::SentenceEncoder* encoder_;
};

}  // namespace anyrig::pipeline
