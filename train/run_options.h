// What every training run takes besides its config: `train tokenizer`, `train generator` and
// `finetune` share these options, so each gains what one gains (resume, time budget,
// fine-tuning, data parallelism).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "train/corpus.h"
#include "train/distributed.h"

namespace anyrig::train {

struct RunOptions {
  std::string config;          // YAML config; empty with init_from: the model's own config
  std::string out_dir;         // checkpoint.h5, model.h5, train.log, caches
  int64_t steps = -1;          // -1: config's train.steps
  int batch = -1;              // -1: config's train.batch (global: all ranks together)
  uint64_t seed = 0;
  bool resume = false;         // continue from out_dir/checkpoint.h5
  std::string init_from;       // start from this model's weights (and statistics)
  int threads = 2;
  double max_minutes = 0;      // > 0: stop (checkpoint + model) after this much wall time
  CorpusOptions corpus;        // manifest or folder, profiles, cache (default out_dir/corpus.h5)
  std::string validation_split = "test";
  bool half_model = false;     // write model.h5 with float16 network weights
  bool quiet = false;          // no progress lines on stderr

  // Fine-tuning (anyrig finetune): parts kept as they are, a learning rate and warm-up that
  // replace the config's, and every holdout_every-th clip of each rig kept out as held-out
  // clips (validation_split "heldout") when the data is a folder.
  std::vector<std::string> freeze;
  double lr = -1;
  int warmup_steps = -1;
  int holdout_every = 0;
  bool reinitialize = false;   // the init_from model's config and statistics, fresh weights
                               // (the no-pre-training baseline of the same budget)
  // Generator only: the init_from generator learnt the tokens of another tokenizer (an earlier
  // version of the one given, same layers and codebook size) and continues on the new tokens.
  bool new_tokenizer = false;

  DistributedOptions distributed;
};

}  // namespace anyrig::train
