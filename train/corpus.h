// Training data (DESIGN.md section 8): clips of a manifest (or a folder of BVH files) brought
// to canonical form at the model's fps, their F_m as float tensors, grouped by rig, with each
// rig's static features and joint-description embeddings; an HDF5 cache so a run starts in
// seconds. Each rig is prepared as inference prepares a user's own BVH file
// (pipeline/network_rig.h).
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "pipeline/network_rig.h"
#include "skeleton/feature_stats.h"
#include "skeleton/features.h"
#include "skeleton/manifest.h"
#include "skeleton/status.h"
#include "tokenizer/config.h"

namespace anyrig::text {
class SentenceEncoder;
}

namespace anyrig::train {

// A rig of the corpus is a rig as the network takes it (pipeline/network_rig.h).
using CorpusRig = pipeline::NetworkRig;

struct CorpusClip {
  std::string file;  // as in the manifest (relative to its folder) or the path
  std::string path;  // the BVH file to read it from
  std::string species, family, split;
  std::vector<std::string> captions;
  int rig = -1;      // index into Corpus::rigs
  double source_fps = 0;
  torch::Tensor features;  // [T, J, 26] float32, raw (not normalised)
  int frames() const { return static_cast<int>(features.size(0)); }
};

struct Corpus {
  std::vector<CorpusRig> rigs;
  std::vector<CorpusClip> clips;
  std::vector<std::string> skipped;  // "file: why" for clips left out (too short, ...)
  int travelled = 0;  // in-place creature loops given root travel (data.root_travel)
};

struct CorpusOptions {
  std::string manifest;        // manifest.jsonl, or
  std::string folder;          // a folder of BVH files (species = family = "unknown"); captions
                               // from FOLDER/captions.jsonl (manifest lines) or a .txt beside
                               // a clip (one caption a line)
  std::vector<std::string> splits = {"train"};  // manifest splits to take
  std::string profiles_dir;    // rig profiles (configs/rigs)
  std::string cache;           // HDF5 cache path; empty: no cache
  bool verbose = true;         // progress on stderr
};

// Reads, canonicalises and featurises every selected clip; embeds each rig's descriptions.
// With a cache whose key (selected entries, data config, format) matches, reads it instead.
Result<Corpus> LoadCorpus(const CorpusOptions& options, const tokenizer::DataConfig& data,
                          text::SentenceEncoder* encoder);

// Raw F_m frames [T, J, 26] on `rig` -> the motion they describe (frame 0 at the origin).
Result<Motion> FeaturesToMotion(const CorpusRig& rig, const torch::Tensor& frames, double fps);

// Raw F_m [T, J, 26] of a clip on `rig` -> the same clip mirrored left/right (skeleton/mirror.h;
// `partners` from MirrorPartners of rig.skeleton), as raw F_m at `fps`.
Result<torch::Tensor> MirroredFeatures(const CorpusRig& rig, const std::vector<int>& partners,
                                       const torch::Tensor& features, double fps,
                                       const FeatureOptions& options);

// Feature statistics of the clips in `clip_indices` (and their rigs).
Result<FeatureStats> ComputeCorpusStats(const Corpus& corpus, const std::vector<int>& clip_indices);

// <source>/../shared/data/manifest.jsonl
std::string DefaultManifest();

}  // namespace anyrig::train
