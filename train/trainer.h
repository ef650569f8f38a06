// The training loop of the tokenizer: data, step, validation, checkpoint, one log line.
// Short and flat on purpose; everything tunable is in the config (tokenizer/config.h).
//
// Determinism: the windows, quantizer dropout, codebook resets and VAE noise of step k are
// functions of (seed, k) only, and a checkpoint holds every tensor that changes (weights,
// codebook EMA state, Adam moments), so --resume continues bit-for-bit.
#pragma once

#include <ostream>

#include "skeleton/status.h"
#include "train/run_options.h"

namespace anyrig::train {

struct TrainTokenizerOptions : RunOptions {
  int validation_clips = 48;   // fixed validation windows (first window of each clip)
};

// Trains; returns when the step budget or the time budget is used up.
Status TrainTokenizer(const TrainTokenizerOptions& options, std::ostream& log);

}  // namespace anyrig::train
