// A canonical rig as the network takes it: the describer's joint descriptions (with a user's
// overrides) and their embeddings, and the static tensors made from them; the rig profile
// chosen for a skeleton. Shared by inference (pipeline/motion_codec.h) and the training corpus
// (train/corpus.h), so a user's own BVH file is prepared as the training rigs were.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "skeleton/canonical.h"
#include "skeleton/feature_stats.h"
#include "skeleton/rig_profile.h"
#include "skeleton/skeleton.h"
#include "skeleton/status.h"
#include "tokenizer/rig_tensors.h"

namespace anyrig::text {
class SentenceEncoder;
}

namespace anyrig::pipeline {

// One canonical rig: what the network needs besides the motion.
struct NetworkRig {
  std::string key;       // digest of names, parents and offsets (clips of one rig share it)
  std::string name;      // manifest skeleton or profile name
  std::string species, family;
  Skeleton skeleton;     // canonical (height 1, Y up, facing +Z, reference pose = rest)
  std::vector<bool> animated;  // [J] t carried (union over the rig's clips)
  std::vector<std::string> descriptions;  // [J] describer sentences
  std::vector<float> text;                // [J * 512] their embeddings (X_t)
  double height = 1;                      // source units
  std::optional<double> cm_per_unit;
  bool human() const { return family == "human"; }
};

// NetworkRig::key of a canonical skeleton: a digest of its joint names, parents and offsets.
std::string RigKey(const Skeleton& skeleton);

// A canonical rig ready for the network, from a canonical rig of skeleton/canonical.h. The
// joint descriptions are the describer's, with the overrides of `descriptions_yaml` (a file
// `anyrig bvh describe -o` wrote and the user edited) when it is not empty.
Result<NetworkRig> PrepareRig(const CanonicalRig& rig, const std::string& name,
                              const std::string& family, text::SentenceEncoder* encoder,
                              const std::string& descriptions_yaml = "");

// The joint-description overrides of a BVH file: CLIP.joints.yaml beside it, else
// joints.yaml in its folder, else "" (none).
std::string DescriptionOverridesFor(const std::string& bvh_path);

// Static tensors of `rig` for the network, normalised with `stats`.
Result<tokenizer::RigTensors> MakeRigTensors(const NetworkRig& rig, const FeatureStats& stats,
                                             int text_dim);

// Rig profile for a skeleton: by `name` when given and found, else by structure, else default.
RigProfile ChooseRigProfile(const std::vector<RigProfile>& profiles, const Skeleton& skeleton,
                            const std::string& name = "");

// <source>/configs/rigs
std::string DefaultProfilesDir();

}  // namespace anyrig::pipeline
