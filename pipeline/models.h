// The models as every command finds them: the sentence encoder, a tokenizer (default
// models/tokenizer.h5 or $ANYRIG_TOKENIZER) and the generator paired with it (default
// models/generator.h5 or $ANYRIG_GENERATOR).
//
//   auto models = LoadModels("", "");            // the defaults
//   if (!models->generator) ... models->generator_status.message() ...
#pragma once

#include <memory>
#include <string>

#include "pipeline/motion_codec.h"
#include "pipeline/motion_generator.h"
#include "skeleton/status.h"
#include "text/sentence_encoder.h"

namespace anyrig::pipeline {

struct Models {
  std::unique_ptr<text::SentenceEncoder> encoder;
  std::unique_ptr<MotionCodec> codec;
  std::unique_ptr<MotionGenerator> generator;  // null when it did not load
  Status generator_status;                    // why not
};

// Empty paths take the defaults. An error when the encoder or the tokenizer does not load;
// a generator that does not load (missing, paired with another tokenizer) leaves `generator`
// null with its reason in `generator_status`, for commands that can do without it.
Result<Models> LoadModels(const std::string& tokenizer_path, const std::string& generator_path,
                          const std::string& profiles_dir = "");

}  // namespace anyrig::pipeline
