#include "train/sampler.h"

#include <algorithm>
#include <map>
#include <random>

namespace anyrig::train {

uint64_t StepSeed(uint64_t seed, int64_t step, uint64_t salt) {
  uint64_t z = seed * 0x9E3779B97F4A7C15ULL + static_cast<uint64_t>(step) * 0xBF58476D1CE4E5B9ULL +
               salt * 0x94D049BB133111EBULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

WindowSampler::WindowSampler(const Corpus& corpus, std::vector<int> clips,
                             const tokenizer::DataConfig& data, int downsample)
    : corpus_(corpus), clips_(std::move(clips)), data_(data), downsample_(downsample) {
  rig_clips_.assign(corpus.rigs.size(), {});
  rig_clip_weight_.assign(corpus.rigs.size(), {});
  for (int c : clips_) {
    const int r = corpus.clips[c].rig;
    rig_clips_[r].push_back(c);
    rig_clip_weight_[r].push_back(corpus.clips[c].frames());
  }
  std::map<std::string, int> species;
  for (size_t r = 0; r < corpus.rigs.size(); ++r) {
    if (rig_clips_[r].empty()) continue;
    double frames = 0;
    for (double w : rig_clip_weight_[r]) frames += w;
    if (corpus.rigs[r].human()) {
      human_rigs_.push_back(static_cast<int>(r));
      human_weight_.push_back(frames);
    } else {
      auto [it, inserted] = species.emplace(corpus.rigs[r].species, static_cast<int>(species_rigs_.size()));
      if (inserted) species_rigs_.push_back({});
      species_rigs_[it->second].push_back(static_cast<int>(r));
    }
  }
  for (size_t s = 0; s < species_rigs_.size(); ++s) creature_species_.push_back(static_cast<int>(s));
}

std::vector<SubBatch> WindowSampler::Sample(uint64_t seed, int64_t step, int batch, int rigs,
                                            int rank, int world) const {
  std::mt19937_64 rng(StepSeed(seed, step, 1));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<SubBatch> all;
  std::vector<std::vector<torch::Tensor>> parts;
  std::vector<double> costs;
  for (int slot = 0; slot < rigs; ++slot) {
    const int windows = batch / rigs + (slot < batch % rigs ? 1 : 0);
    // draw the rig
    int rig;
    const bool creature = !creature_species_.empty() &&
                          (human_rigs_.empty() || unit(rng) < data_.creature_share);
    if (creature) {
      const auto& species = species_rigs_[std::uniform_int_distribution<size_t>(
          0, species_rigs_.size() - 1)(rng)];
      rig = species[std::uniform_int_distribution<size_t>(0, species.size() - 1)(rng)];
    } else {
      std::discrete_distribution<size_t> pick(human_weight_.begin(), human_weight_.end());
      rig = human_rigs_[pick(rng)];
    }
    // draw the clips, then the window length every clip of the sub-batch has
    std::discrete_distribution<size_t> pick_clip(rig_clip_weight_[rig].begin(),
                                                 rig_clip_weight_[rig].end());
    SubBatch sb;
    sb.rig = rig;
    sb.slot = slot;
    int length = data_.window;
    for (int w = 0; w < windows; ++w) {
      const int c = rig_clips_[rig][pick_clip(rng)];
      sb.clips.push_back(c);
      length = std::min(length, corpus_.clips[c].frames());
    }
    length -= length % downsample_;
    parts.emplace_back();
    for (int c : sb.clips) {
      const int frames = corpus_.clips[c].frames();
      const int start = std::uniform_int_distribution<int>(0, frames - length)(rng);
      parts.back().push_back(corpus_.clips[c].features.narrow(0, start, length));
    }
    costs.push_back(static_cast<double>(windows) * length *
                    corpus_.rigs[rig].skeleton.num_joints());
    all.push_back(std::move(sb));
  }
  // every slot is drawn on every rank, so every rank's stream is the same
  const std::vector<int> owner = BalanceSlots(costs, world);
  std::vector<SubBatch> out;
  for (size_t slot = 0; slot < all.size(); ++slot) {
    if (owner[slot] != rank) continue;
    all[slot].features = torch::stack(parts[slot]);
    out.push_back(std::move(all[slot]));
  }
  return out;
}

std::vector<int> BalanceSlots(const std::vector<double>& costs, int world) {
  std::vector<int> order(costs.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return costs[a] > costs[b]; });
  std::vector<double> load(std::max(world, 1), 0.0);
  std::vector<int> owner(costs.size(), 0);
  for (int slot : order) {
    const int r = static_cast<int>(std::min_element(load.begin(), load.end()) - load.begin());
    owner[slot] = r;
    load[r] += costs[slot];
  }
  return owner;
}

std::vector<SubBatch> WindowSampler::Fixed(int max_clips) const {
  std::vector<int> picked;
  const int n = static_cast<int>(clips_.size());
  const int take = std::min(n, max_clips);
  for (int i = 0; i < take; ++i) picked.push_back(clips_[static_cast<size_t>(i) * n / take]);
  std::map<std::pair<int, int>, SubBatch> groups;  // (rig, length)
  for (int c : picked) {
    const CorpusClip& clip = corpus_.clips[c];
    int length = std::min(data_.window, clip.frames());
    length -= length % downsample_;
    SubBatch& sb = groups[{clip.rig, length}];
    sb.rig = clip.rig;
    sb.clips.push_back(c);
  }
  std::vector<SubBatch> out;
  for (auto& [key, sb] : groups) {
    std::vector<torch::Tensor> parts;
    for (int c : sb.clips) parts.push_back(corpus_.clips[c].features.narrow(0, 0, key.second));
    sb.features = torch::stack(parts);
    out.push_back(std::move(sb));
  }
  return out;
}

}  // namespace anyrig::train
