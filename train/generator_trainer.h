// The generator's data and training loop (DESIGN.md section 5). The training clips are
// tokenized once by the paired tokenizer into a cached token corpus (HDF5 token file beside
// the run); creature loops are repeated to a few seconds so generation can ask for more than
// one cycle (their in-place root already travels: skeleton/root_travel.h). A step draws a
// batch of (clip, caption) pairs, half from creatures (species uniform), crops each, and
// trains all three parts at once:
//   masked transformer   cosine-scheduled masking with BERT corruption, CE on masked positions;
//   residual transformer a random layer q in [1, Q), CE on every position;
//   length estimator     CE on the clip's token count.
// Captions are dropped to the null condition with probability train.cond_drop. Every draw is
// a function of (seed, step), so --resume continues bit-for-bit.
#pragma once

#include <torch/torch.h>

#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "skeleton/features.h"
#include "skeleton/manifest.h"
#include "skeleton/status.h"
#include "tokenizer/rig_tensors.h"
#include "train/corpus.h"
#include "train/run_options.h"

namespace anyrig::text {
class SentenceEncoder;
}
namespace anyrig::pipeline {
class MotionCodec;
}

namespace anyrig::train {

struct TokenSequence {
  std::string file, species, family, split;
  int rig = -1;                 // index into TokenCorpus::rigs
  torch::Tensor tokens;         // [T', Q] int64
  std::vector<int> captions;    // rows of TokenCorpus::text
  bool looped = false;          // a creature loop repeated to train.loop_seconds
  bool mirrored = false;        // the clip mirrored left/right (train.mirror)
  bool segment = false;         // a caption segment of a clip (train.segments)
};

struct TokenCorpus {
  std::vector<tokenizer::RigTensors> rigs;
  std::vector<std::string> rig_names;
  std::vector<TokenSequence> sequences;
  std::vector<std::string> captions;
  torch::Tensor text;           // [captions, 512] sentence embeddings
};

struct TokenCorpusOptions {
  double loop_seconds = 4.0;  // creature loops repeated to at least this length
  // Mirrored copies of every "train" clip whose rig has left/right joint names
  // (skeleton/mirror.h), their captions' sides swapped; `features` gives their contacts.
  bool mirror = false;
  FeatureOptions features;
  // Caption segments by clip file (the manifest's, ManifestSegments): each a sequence of its
  // own, cut from its clip's tokens (and from its mirrored copy's, sides swapped).
  std::map<std::string, std::vector<CaptionSegment>> segments;
  std::string cache;          // HDF5 tokens file; empty: none
  bool verbose = true;
};

// Tokens of every clip of `corpus` (read from `options.cache` when it holds this tokenizer's
// tokens of the same clips; written there otherwise), with caption embeddings.
Result<TokenCorpus> BuildTokenCorpus(const pipeline::MotionCodec& codec, const Corpus& corpus,
                                     text::SentenceEncoder* encoder,
                                     const TokenCorpusOptions& options);

// The caption segments of a manifest's clips by file; none when it has none or cannot be read
// (LoadCorpus has read it already and reported what is wrong).
std::map<std::string, std::vector<CaptionSegment>> ManifestSegments(const std::string& manifest);

// True when a creature clip's last frame repeats its first (local rotations within
// `tolerance` of the 6D features): a loop.
bool IsLoop(const torch::Tensor& features, double tolerance = 0.05);
// A loop [T, J, 26] repeated (frames 1.. of each further cycle) to at least `frames` frames.
torch::Tensor RepeatLoop(const torch::Tensor& features, int frames);

struct TrainGeneratorOptions : RunOptions {
  std::string tokenizer;        // the paired tokenizer model (default models/tokenizer.h5)
};

Status TrainGenerator(const TrainGeneratorOptions& options, std::ostream& log);

}  // namespace anyrig::train
