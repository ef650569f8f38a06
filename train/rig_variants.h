// Rig-variant augmentation for retargeting (train.rig_variants, train.retarget_share).
//
// SATA trains reconstruction only: each window is encoded and decoded on its own rig. With
// seven human rigs and one rig per creature species, the decoder can tie a pose to the exact
// bone lengths it saw, and a rig it never saw gets the motion distorted. Here every training
// rig gets K canonical variants with known ground truth (the same local rotations on the
// changed rig), and a share of the sub-batches is encoded on one rig and decoded on the
// other, so the loss is a retargeting loss:
//   even k: every bone length scaled by a factor in [0.8, 1.25] (mirror pairs alike);
//   odd k:  the same, plus a joint inserted at a random point of about half the limb bones
//           (identity rotation) and, in half of them, the side names in the other convention
//           (Hand_L <-> LeftHand).
// The benchmark of `anyrig eval tokenizer --retarget` applies fixed transforms of this kind to
// test clips; its inserted variant (every limb bone split in the middle, every name
// converted) is one member of this distribution among many thousands.
//
// Reference-pose variants (train.reference_variants): a rig that matches no profile (a user's
// rig, the benchmark's cross variant) is referenced to its BVH rest pose where plausible, else
// to its frame 0, with its axes detected from that pose (up from the legs, facing from the
// sides) and its height measured in it. Training rigs are referenced to a pinned standing pose.
// Each reference-pose variant is shape variant k % rig_variants (or the base itself) put
// through that same unprofiled path: MakeCanonicalRig with the reference pose taken from a
// training frame of its rig (frame 0 of a clip half of the time, as a user's clip gives it,
// else any frame), root rotation included. So the same world motion arrives as other local
// rotations, other offsets, another facing and another scale, and encoding on one reference and
// decoding on another is in the loss too.
#pragma once

#include <optional>

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "skeleton/feature_stats.h"
#include "skeleton/features.h"
#include "skeleton/canonical.h"
#include "skeleton/status.h"
#include "tokenizer/rig_tensors.h"
#include "train/corpus.h"

namespace anyrig::text {
class SentenceEncoder;
}

namespace anyrig::train {

struct VariantRig {
  CorpusRig rig;                  // canonical: height 1, rest = reference pose
  tokenizer::RigTensors tensors;  // for the network, normalised with the model's statistics
  int base = -1;                  // the corpus rig it varies
  std::vector<int> source_of;     // [J'] joint of the base rig, -1 for an inserted joint
  double length_scale = 1;        // divides every length (the variant's height back to 1)
  double root_scale = 1;          // the root path's factor (rest root height ratio)
  // Reference-pose variants: canonical form of the shape variant (reference->source) with a
  // frame of its motion as the reference pose; rig.skeleton is reference->skeleton.
  std::optional<CanonicalRig> reference;
};

// `per_rig` shape variants of every corpus rig, then `reference_per_rig` reference-pose
// variants whose poses come from frames of `pose_clips` (corpus clip indices: the training
// clips) of that rig; a rig without such clips gets none. A function of (seed, rig key, k)
// and the clips only. Joint descriptions are the describer's (a base rig's overrides file
// does not apply). `standing` (the standing intake): each reference-pose variant's reference
// is the standing pose derived from one whole clip, as a user's single file gets it.
Result<std::vector<std::vector<VariantRig>>> MakeVariantRigs(
    const Corpus& corpus, int per_rig, uint64_t seed, const FeatureStats& stats, int text_dim,
    text::SentenceEncoder* encoder, int reference_per_rig = 0,
    const std::vector<int>& pose_clips = {}, bool standing = false);

// Raw F_m windows [b, T, J, 26] of `base` at `fps` -> the same motion on `variant`:
// [b, T, J', 26].
// The root keeps its path scaled by root_scale (a reference-pose variant: then put in its
// canonical form), then each window is shifted vertically so its lowest points (5th
// percentile over frames) stand where the base window's do.
Result<torch::Tensor> VariantFeatures(const CorpusRig& base, const VariantRig& variant,
                                      const torch::Tensor& windows, double fps,
                                      const FeatureOptions& options);

// A joint name in the other side convention: Hand_L <-> LeftHand, Hand_R <-> RightHand;
// other names unchanged.
std::string OtherSideConvention(const std::string& name);

}  // namespace anyrig::train
