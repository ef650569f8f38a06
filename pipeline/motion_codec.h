// The tokenizer at work on BVH files: a clip in, 6 layers of tokens out, and tokens back to
// motion on any rig. Long clips run as windows of data.window frames overlapping by
// data.overlap (64 and 16 by default): token streams take each token from the window whose
// middle is closest, decoded outputs are cross-faded over each overlap.
//
//   auto codec = MotionCodec::Load(DefaultTokenizerPath(), encoder);
//   auto clip = codec->PrepareClip("walk.bvh");            // canonical form + features
//   auto tokens = codec->Tokenize(*clip);                   // [T / 4, 6] int32
//   auto target = codec->PrepareRig("fox.bvh");             // any rig, motion optional
//   auto motion = codec->Detokenize(*tokens, *target, clip->source_fps);
#pragma once

#include <torch/torch.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/network_rig.h"
#include "skeleton/canonical.h"
#include "skeleton/feature_path.h"
#include "skeleton/status.h"
#include "tokenizer/model.h"

namespace anyrig::text {
class SentenceEncoder;
}

namespace anyrig::pipeline {

// $ANYRIG_TOKENIZER if set, else <source>/models/tokenizer.h5.
std::string DefaultTokenizerPath();

// Memory bound: preparing a clip holds it whole (source, resampled, features), about
// ClipBytes of memory; PrepareClip refuses a clip above MaxClipBytes ($ANYRIG_MAX_CLIP_GB,
// default 4 GB: about 300k frames of a 22-joint rig at 30 fps) with an error that says how
// many frames fit, instead of running out of memory.
double ClipBytes(int64_t frames, int joints, double source_fps, double model_fps);
double MaxClipBytes();

// A rig ready to receive motion (the target of decoding).
struct PreparedRig {
  std::string name;        // file path (messages)
  Skeleton source;         // as read
  CanonicalRig canonical;
  double ground_level = 0;  // source units along the rig's up axis
  NetworkRig rig;
  tokenizer::RigTensors tensors;
  std::string hash;        // of the canonical rig (token files record it)
  std::string read_note;   // a character file: which clip was read (ReadMotionFile)
};

// A clip ready to encode: its rig plus the motion at the model's fps.
struct PreparedClip {
  PreparedRig target;       // the clip's own rig (reconstruction decodes onto it)
  Motion source_motion;     // as read, at source_fps
  double source_fps = 0;
  FeatureClip features;     // canonical form and F_m at the model fps
};

// Where a retargeted motion starts on `target`: the source clip's frame-0 heading and ground
// position, turned from the source's canonical frame into the target's. Each canonical frame
// faces its rig's reference pose along +Z, so without the turn the output would face the way
// the source does relative to its rig's reference facing: a target rig whose reference pose
// faces another way in its file (an unprofiled rig referenced to its frame 0, say) would get
// the motion turned by the difference. The files' worlds are aligned by their up axes.
RootStart RetargetStart(const PreparedClip& clip, const PreparedRig& target);

class MotionCodec {
 public:
  static Result<std::unique_ptr<MotionCodec>> Load(const std::string& model_path,
                                                   text::SentenceEncoder* encoder,
                                                   const std::string& profiles_dir = "");
  MotionCodec(std::unique_ptr<tokenizer::TokenizerModel> model, text::SentenceEncoder* encoder,
              std::vector<RigProfile> profiles);

  const tokenizer::TokenizerModel& model() const { return *model_; }
  std::string model_hash() const { return model_hash_; }

  // Reads a BVH or character file (.glb .gltf .fbx .dae: its clip `clip`, default the first;
  // skeleton/scene_file.h). PrepareRig accepts a rig without motion; PrepareClip needs at
  // least two frames. Errors name the file. Joint-description overrides beside a file are
  // applied (DescriptionOverridesFor in pipeline/network_rig.h).
  Result<PreparedRig> PrepareRig(const std::string& path, const std::string& clip = "") const;
  Result<PreparedRig> PrepareRig(const Skeleton& skeleton, const Motion& motion,
                                 const std::string& name,
                                 const std::string& descriptions_yaml = "") const;
  // The same with `profile` in place of the one ProfileFor(skeleton) chooses.
  Result<PreparedRig> PrepareRig(const Skeleton& skeleton, const Motion& motion,
                                 const std::string& name, const std::string& descriptions_yaml,
                                 const RigProfile& profile) const;
  // The rig profile PrepareRig uses for `skeleton`: the best match among the codec's
  // profiles, else one derived from the skeleton.
  RigProfile ProfileFor(const Skeleton& skeleton) const;
  Result<PreparedClip> PrepareClip(const std::string& path, const std::string& clip = "") const;
  Result<PreparedClip> PrepareClip(const Skeleton& skeleton, const Motion& motion,
                                   const std::string& name,
                                   const std::string& descriptions_yaml = "") const;

  // Tokens [ceil(T / downsample), layers] int32 of the clip's model-fps frames (rvq only).
  Result<torch::Tensor> Tokenize(const PreparedClip& clip) const;
  // The same for raw F_m [T, J, 26] at the model's fps on a rig (a corpus clip).
  Result<torch::Tensor> TokenizeFeatures(const torch::Tensor& features,
                                         const tokenizer::RigTensors& rig) const;
  // Token ids [N, layers] -> their quantised latents [N, latent_dim] (the sum of the codes).
  torch::Tensor TokenLatents(const torch::Tensor& tokens) const;
  // Tokens -> normalised... -> raw 14-D output features [T, J, 14] on `target` at model fps.
  Result<torch::Tensor> DecodeTokens(const torch::Tensor& tokens, const PreparedRig& target) const;
  // Encode, quantise and decode window by window, cross-fading the outputs: [T, J, 14] raw.
  torch::Tensor ReconstructFeatures(const PreparedClip& clip, const PreparedRig& target) const;

  // Raw output features at the model fps -> motion on the target's own rig at `fps`,
  // starting where `start` says (heading, ground position in canonical units); exactly
  // `frames` frames when that is >= 0 (past the output's end, its last frame holds).
  Result<Motion> ToMotion(const torch::Tensor& output, const PreparedRig& target, double fps,
                          const RootStart& start = {}, int frames = -1) const;

  // Conveniences: the whole path, as the CLI runs it. Reconstruct and Retarget give the
  // source's frame count at its fps; Detokenize gives `frames` when >= 0. Retarget starts the
  // output where RetargetStart says, so it faces the way the source does in the world.
  Result<Motion> Reconstruct(const PreparedClip& clip) const;
  Result<Motion> Retarget(const PreparedClip& clip, const PreparedRig& target) const;
  Result<Motion> Detokenize(const torch::Tensor& tokens, const PreparedRig& target, double fps,
                            int model_frames = -1, int frames = -1) const;

 private:
  // Window starts over `frames` (a multiple of the down-sampling) and each window's length.
  std::vector<std::pair<int, int>> Windows(int frames) const;
  // Windows go through the network several at a time, one dense batch [B, window, J, C]:
  // fewer, larger calls. B shrinks as the rig grows, so memory stays bounded.
  int WindowsPerBatch(int joints) const;
  // Calls fn(first, count) for consecutive batches of WindowsPerBatch(joints) windows.
  void ForEachWindowBatch(size_t windows, int joints,
                          const std::function<void(size_t first, size_t count)>& fn) const;
  // Windows [first, first + count) of `input` [1, Tp, J, 26] encoded on `rig`, then (an RVQ
  // model) quantized with every layer: latents [count, n, L] and ids [count, n, Q] (ids
  // undefined for a VAE model, whose latents are the means).
  struct EncodedWindows {
    torch::Tensor latents, ids;
  };
  EncodedWindows EncodeWindows(const torch::Tensor& input,
                               const std::vector<std::pair<int, int>>& windows, size_t first,
                               size_t count, const tokenizer::RigTensors& rig) const;
  torch::Tensor Blend(const std::vector<torch::Tensor>& outputs,
                      const std::vector<std::pair<int, int>>& windows, int frames) const;
  // Raw [T, J, 26] -> normalised [1, Tp, J, 26], Tp a multiple of the down-sampling.
  torch::Tensor PaddedInput(const torch::Tensor& features, const tokenizer::RigTensors& rig,
                            int* padded_frames) const;

  std::unique_ptr<tokenizer::TokenizerModel> model_;
  text::SentenceEncoder* encoder_;
  std::vector<RigProfile> profiles_;
  std::string model_hash_;
};

}  // namespace anyrig::pipeline
