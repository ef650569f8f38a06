// Normalisation statistics of the motion features (skeleton/features.h): mean and std per
// channel, accumulated over a set of clips, stored as YAML, and the normalise / denormalise
// helpers the tokenizer applies to its inputs and outputs.
//
// Channels and the samples each one counts:
//   dynamic [26]  every joint-frame, except r (root joints only: zero by definition elsewhere)
//                 and t (only joints whose translation is animated, see AnimatedTranslationJoints).
//   static  [6]   X_g xyz then X_l xyz, every joint of every rig added (the root's X_l, which
//                 is always 0, included).
// std = population std (divide by n), raised to FeatureStatsOptions::std_floor; a channel that
// saw no sample gets mean 0, std 1 (normalising leaves it unchanged).
#pragma once

#include <string>
#include <vector>

#include "skeleton/features.h"
#include "skeleton/status.h"

namespace anyrig {

constexpr int kStaticFeatureDim = 6;  // X_g 3, X_l 3

struct FeatureStatsOptions {
  // Smallest std a channel gets, so a nearly constant channel does not turn rounding noise
  // into huge inputs (at most 1e3 x here). Exactly constant channels (the root's x0 and x2,
  // always 0 in its own facing frame) stay 0. The smallest real stds over the 927 canonical
  // corpus clips at their native fps are about 0.005 (vq0, r1), above the floor.
  double std_floor = 1e-3;
};

struct FeatureStats {
  double std_floor = 1e-3;
  std::vector<double> dynamic_mean;   // [26]
  std::vector<double> dynamic_std;    // [26], >= std_floor
  std::vector<double> dynamic_count;  // [26] samples seen (joint-frames)
  std::vector<double> static_mean;    // [6]
  std::vector<double> static_std;     // [6]
  std::vector<double> static_count;   // [6] samples seen (joints)
};

// Streaming accumulation (per-clip mean and squared deviations merged with Chan's formula, in
// double): the result does not depend on how the data is split into clips, up to rounding.
class FeatureStatsAccumulator {
 public:
  FeatureStatsAccumulator();
  // `animated_translation` [J]: joints whose t channels count. Errors on a wrong shape.
  Status AddClip(const DynamicFeatures& features, const std::vector<bool>& animated_translation);
  void AddRig(const StaticFeatures& rig);
  // Adds everything `other` has seen (for per-thread accumulators).
  void Merge(const FeatureStatsAccumulator& other);
  FeatureStats Finish(const FeatureStatsOptions& options = {}) const;

 private:
  struct Moments {
    double count = 0.0, mean = 0.0, m2 = 0.0;
    void Merge(const Moments& other);
  };
  std::vector<Moments> dynamic_;  // [26]
  std::vector<Moments> static_;   // [6]
};

// YAML text:
//   format: anyrig-feature-stats
//   version: 1
//   std_floor: 0.001
//   dynamic: {channels: [q0, ...], mean: [...], std: [...], count: [...]}
//   static: {channels: [Xg0, Xg1, Xg2, Xl0, Xl1, Xl2], mean: [...], std: [...], count: [...]}
// Numbers are written with 17 significant digits, so loading gives back the same doubles.
std::string FeatureStatsToYaml(const FeatureStats& stats);
// Strict: a missing, unknown or mis-sized key, a non-number, a channel list that differs, or
// a std that is not positive is an error naming the key (e.g. "dynamic.std[4]").
// `name` prefixes messages (a file path).
Result<FeatureStats> FeatureStatsFromYaml(const std::string& text,
                                          const std::string& name = "feature stats");
// Writes a temporary file next to `path` and renames it.
Status SaveFeatureStats(const std::string& path, const FeatureStats& stats);
Result<FeatureStats> LoadFeatureStats(const std::string& path);

// (v - mean) / std per channel, in place. r is normalised at the root only and t only at
// joints flagged in `animated_translation` ([J]; empty = every non-root joint); those channels
// are set to 0 elsewhere, so "absent" stays 0. Denormalise is the exact inverse on the same
// entries (and zeroes the same others). Errors on a wrong shape.
Status NormalizeDynamic(const FeatureStats& stats, const std::vector<bool>& animated_translation,
                        DynamicFeatures* features);
Status DenormalizeDynamic(const FeatureStats& stats, const std::vector<bool>& animated_translation,
                          DynamicFeatures* features);
// The same for the 14-D output layout (q, t, r, c use the stats of their dynamic channels).
Status NormalizeOutput(const FeatureStats& stats, const std::vector<bool>& animated_translation,
                       OutputFeatures* features);
Status DenormalizeOutput(const FeatureStats& stats, const std::vector<bool>& animated_translation,
                         OutputFeatures* features);
// [J, 6] normalised [X_g, X_l] per joint: the input of the static projection.
// Errors when the stats or the rig arrays have the wrong sizes.
Result<std::vector<double>> NormalizedStaticInput(const FeatureStats& stats,
                                                  const StaticFeatures& rig);

}  // namespace anyrig
