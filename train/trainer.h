// The training loop of the tokenizer: data, step, validation, checkpoint, one log line.
// Short and flat on purpose; everything tunable is in the config (tokenizer/config.h).
//
// Determinism: the windows, quantizer dropout, codebook resets and VAE noise of step k are
// functions of (seed, k) only, and a checkpoint holds every tensor that changes (weights,
// codebook EMA state, Adam moments), so --resume continues bit-for-bit.
#pragma once

#include <cstdint>
#include <ostream>
#include <string>

#include "skeleton/status.h"
#include "train/corpus.h"

namespace anyrig::train {

struct TrainTokenizerOptions {
  std::string config;          // configs/tokenizer/<name>.yaml
  std::string out_dir;         // checkpoint.h5, model.h5, train.log, corpus cache
  int64_t steps = -1;          // -1: config's train.steps
  int batch = -1;              // -1: config's train.batch (global windows per step)
  uint64_t seed = 0;
  bool resume = false;         // continue from out_dir/checkpoint.h5
  std::string init_from;       // start from this model's weights and statistics
  int threads = 2;
  double max_minutes = 0;      // > 0: stop (checkpoint + model) after this much wall time
  CorpusOptions corpus;        // manifest or folder, profiles, cache (default out_dir/corpus.h5)
  std::string validation_split = "test";
  int validation_clips = 48;
  bool half_model = false;     // write model.h5 with float16 network weights
  bool quiet = false;          // no progress lines on stderr
};

// Trains; returns when the step budget or the time budget is used up.
Status TrainTokenizer(const TrainTokenizerOptions& options, std::ostream& log);

}  // namespace anyrig::train
