// Window sampler: which windows make up a training step. Each step draws `rigs_per_step`
// rigs (a creature rig with probability data.creature_share: species uniformly, so 29 species
// of a few loops each are not drowned by 56 minutes of human capture; else a human rig by its
// minutes of motion), then windows of that rig's clips (clips by length, start uniform). Each
// rig is one dense sub-batch. Everything is a function of (seed, step), so a resumed run and
// N data-parallel ranks see the same windows as one uninterrupted process.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "tokenizer/config.h"
#include "train/corpus.h"

namespace anyrig::train {

struct SubBatch {
  int rig = -1;
  int slot = 0;            // position in the step's global list of sub-batches
  torch::Tensor features;  // [b, T, J, 26] raw
  std::vector<int> clips;  // [b] clip of each window
};

class WindowSampler {
 public:
  // `clips`: indices into corpus.clips that may be drawn.
  WindowSampler(const Corpus& corpus, std::vector<int> clips, const tokenizer::DataConfig& data,
                int downsample);

  // The sub-batches of `step`; with world > 1, rank r keeps the slots BalanceSlots gives it
  // (by windows x frames x joints). `batch` windows are split over `rigs` slots as evenly as
  // possible.
  std::vector<SubBatch> Sample(uint64_t seed, int64_t step, int batch, int rigs, int rank = 0,
                               int world = 1) const;

  // Fixed validation windows: the first window of each clip (at most `max_clips`, evenly
  // spread over the list), grouped by rig.
  std::vector<SubBatch> Fixed(int max_clips) const;

 private:
  const Corpus& corpus_;
  std::vector<int> clips_;
  tokenizer::DataConfig data_;
  int downsample_;
  std::vector<int> human_rigs_, creature_species_;      // indices into rigs_of_
  std::vector<double> human_weight_;
  std::vector<std::vector<int>> species_rigs_;          // creature species -> rigs
  std::vector<std::vector<int>> rig_clips_;             // rig -> clips
  std::vector<std::vector<double>> rig_clip_weight_;
};

// The rank of each slot: the largest cost first, each to the rank with the least so far (ties:
// the lower slot, the lower rank), so the ranks of a data-parallel step finish about together
// (rigs of 22 and 100 joints differ fourfold). A function of the costs alone: every rank
// computes the same assignment.
std::vector<int> BalanceSlots(const std::vector<double>& costs, int world);

// splitmix64 of (seed, step, salt): the per-step random seed.
uint64_t StepSeed(uint64_t seed, int64_t step, uint64_t salt);

}  // namespace anyrig::train
