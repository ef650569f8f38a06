#include "skeleton/feature_stats.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "skeleton/features.h"

namespace anyrig {
namespace {

// [T, J, 26] filled with seeded normal values, scaled per channel so channels differ.
DynamicFeatures RandomFeatures(std::mt19937* rng, int frames, int joints) {
  std::normal_distribution<double> normal;
  DynamicFeatures f;
  f.Reset(frames, joints, kDynamicFeatureDim, 20.0);
  for (int t = 0; t < frames; ++t) {
    for (int j = 0; j < joints; ++j) {
      for (int c = 0; c < kDynamicFeatureDim; ++c)
        f.at(t, j)[c] = 0.1 * c + (1.0 + 0.2 * c) * normal(*rng);
    }
  }
  return f;
}

void ExpectContains(const std::string& text, const std::string& part) {
  EXPECT_NE(text.find(part), std::string::npos) << "'" << text << "' lacks '" << part << "'";
}

TEST(FeatureStatsTest, KnownMeanAndStdWithMasks) {
  // Two clips of 2 joints; channel x0 holds 1..6 over the joint-frames of both clips.
  DynamicFeatures a, b;
  a.Reset(2, 2, kDynamicFeatureDim, 30.0);
  b.Reset(1, 2, kDynamicFeatureDim, 30.0);
  double value = 1.0;
  for (DynamicFeatures* f : {&a, &b}) {
    for (int t = 0; t < f->num_frames; ++t) {
      for (int j = 0; j < 2; ++j) {
        f->at(t, j)[kFeatureX] = value++;
        f->at(t, j)[kFeatureC] = 0.5;                      // constant: std floored
        f->at(t, j)[kFeatureR + 3] = j == 0 ? 0.0 : 99.0;  // non-root r must be ignored
        f->at(t, j)[kFeatureT] = j == 1 ? 2.0 * t : 50.0;  // root t ignored, joint 1 animated
      }
    }
  }
  a.at(1, 0)[kFeatureR + 3] = 3.0;  // root heights 0, 3 (clip a) and 0 (clip b)
  FeatureStatsAccumulator acc;
  ASSERT_TRUE(acc.AddClip(a, {false, true}).ok());
  ASSERT_TRUE(acc.AddClip(b, {false, true}).ok());
  const FeatureStats s = acc.Finish();
  EXPECT_DOUBLE_EQ(s.dynamic_mean[kFeatureX], 3.5);
  EXPECT_DOUBLE_EQ(s.dynamic_std[kFeatureX], std::sqrt(35.0 / 12.0));
  EXPECT_EQ(s.dynamic_count[kFeatureX], 6.0);
  EXPECT_DOUBLE_EQ(s.dynamic_mean[kFeatureC], 0.5);
  EXPECT_EQ(s.dynamic_std[kFeatureC], 1e-3);  // the floor
  EXPECT_EQ(s.dynamic_count[kFeatureR + 3], 3.0);
  EXPECT_DOUBLE_EQ(s.dynamic_mean[kFeatureR + 3], 1.0);
  EXPECT_DOUBLE_EQ(s.dynamic_std[kFeatureR + 3], std::sqrt(2.0));
  // t of joint 1: 0, 2 (clip a), 0 (clip b).
  EXPECT_EQ(s.dynamic_count[kFeatureT], 3.0);
  EXPECT_DOUBLE_EQ(s.dynamic_mean[kFeatureT], 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(s.dynamic_std[kFeatureT], std::sqrt(8.0 / 9.0));

  // No animated joint anywhere: t channels are unseen, mean 0, std 1.
  FeatureStatsAccumulator none;
  ASSERT_TRUE(none.AddClip(a, {false, false}).ok());
  const FeatureStats n = none.Finish();
  EXPECT_EQ(n.dynamic_count[kFeatureT], 0.0);
  EXPECT_EQ(n.dynamic_mean[kFeatureT], 0.0);
  EXPECT_EQ(n.dynamic_std[kFeatureT], 1.0);

  FeatureStatsOptions options;
  options.std_floor = 1e-6;
  EXPECT_EQ(acc.Finish(options).dynamic_std[kFeatureC], 1e-6);
}

TEST(FeatureStatsTest, ResultDoesNotDependOnHowClipsAreSplit) {
  std::mt19937 rng(1);
  const DynamicFeatures whole = RandomFeatures(&rng, 30, 4);
  DynamicFeatures first, second;
  first.Reset(12, 4, kDynamicFeatureDim, 20.0);
  second.Reset(18, 4, kDynamicFeatureDim, 20.0);
  const size_t split = 12 * 4 * kDynamicFeatureDim;
  std::copy(whole.values.begin(), whole.values.begin() + split, first.values.begin());
  std::copy(whole.values.begin() + split, whole.values.end(), second.values.begin());
  const std::vector<bool> mask{false, true, false, true};
  FeatureStatsAccumulator one, two, merged_a, merged_b;
  ASSERT_TRUE(one.AddClip(whole, mask).ok());
  ASSERT_TRUE(two.AddClip(first, mask).ok());
  ASSERT_TRUE(two.AddClip(second, mask).ok());
  ASSERT_TRUE(merged_a.AddClip(first, mask).ok());
  ASSERT_TRUE(merged_b.AddClip(second, mask).ok());
  merged_a.Merge(merged_b);
  const FeatureStats s1 = one.Finish(), s2 = two.Finish(), s3 = merged_a.Finish();
  for (int c = 0; c < kDynamicFeatureDim; ++c) {
    EXPECT_NEAR(s1.dynamic_mean[c], s2.dynamic_mean[c], 1e-12) << c;
    EXPECT_NEAR(s1.dynamic_std[c], s2.dynamic_std[c], 1e-12) << c;
    EXPECT_NEAR(s1.dynamic_mean[c], s3.dynamic_mean[c], 1e-12) << c;
    EXPECT_NEAR(s1.dynamic_std[c], s3.dynamic_std[c], 1e-12) << c;
    EXPECT_EQ(s1.dynamic_count[c], s3.dynamic_count[c]);
  }
  // Brute force for one channel of every joint.
  double sum = 0.0, sum2 = 0.0;
  for (int t = 0; t < 30; ++t) {
    for (int j = 0; j < 4; ++j) sum += whole.at(t, j)[kFeatureVq + 2];
  }
  const double mean = sum / 120.0;
  for (int t = 0; t < 30; ++t) {
    for (int j = 0; j < 4; ++j) sum2 += std::pow(whole.at(t, j)[kFeatureVq + 2] - mean, 2);
  }
  EXPECT_NEAR(s1.dynamic_mean[kFeatureVq + 2], mean, 1e-12);
  EXPECT_NEAR(s1.dynamic_std[kFeatureVq + 2], std::sqrt(sum2 / 120.0), 1e-12);
}

TEST(FeatureStatsTest, StaticStatsOverRigs) {
  StaticFeatures rig;
  rig.num_joints = 2;
  rig.global_position = {0, 0, 0, 1, 2, 3};
  rig.local_offset = {0, 0, 0, 1, 2, 3};
  StaticFeatures other;
  other.num_joints = 1;
  other.global_position = {4, 4, 4};
  other.local_offset = {0, 0, 0};
  FeatureStatsAccumulator acc;
  acc.AddRig(rig);
  acc.AddRig(other);
  const FeatureStats s = acc.Finish();
  EXPECT_EQ(s.static_count[0], 3.0);
  EXPECT_DOUBLE_EQ(s.static_mean[0], 5.0 / 3.0);  // Xg x: 0, 1, 4
  EXPECT_DOUBLE_EQ(s.static_std[0], std::sqrt((25.0 + 4.0 + 49.0) / 9.0 / 3.0));
  EXPECT_DOUBLE_EQ(s.static_mean[5], 1.0);  // Xl z: 0, 3, 0
  EXPECT_DOUBLE_EQ(s.static_std[5], std::sqrt(2.0));

  Result<std::vector<double>> input = NormalizedStaticInput(s, rig);
  ASSERT_TRUE(input.ok());
  ASSERT_EQ(input->size(), 12u);
  EXPECT_DOUBLE_EQ((*input)[6 + 5], (3.0 - 1.0) / std::sqrt(2.0));  // joint 1, Xl z
  EXPECT_DOUBLE_EQ((*input)[0], (0.0 - 5.0 / 3.0) / s.static_std[0]);
  EXPECT_FALSE(NormalizedStaticInput(FeatureStats{}, rig).ok());
}

FeatureStats SomeStats() {
  std::mt19937 rng(3);
  FeatureStatsAccumulator acc;
  EXPECT_TRUE(acc.AddClip(RandomFeatures(&rng, 7, 3), {false, true, false}).ok());
  StaticFeatures rig;
  rig.num_joints = 2;
  rig.global_position = {0, 0, 0, 0.1, 0.7, -0.3};
  rig.local_offset = {0, 0, 0, 0.1, 0.7, -0.3};
  acc.AddRig(rig);
  return acc.Finish();
}

TEST(FeatureStatsTest, YamlRoundTripIsExact) {
  const FeatureStats s = SomeStats();
  const std::string yaml = FeatureStatsToYaml(s);
  ExpectContains(yaml, "format: anyrig-feature-stats");
  Result<FeatureStats> back = FeatureStatsFromYaml(yaml);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->dynamic_mean, s.dynamic_mean);
  EXPECT_EQ(back->dynamic_std, s.dynamic_std);
  EXPECT_EQ(back->dynamic_count, s.dynamic_count);
  EXPECT_EQ(back->static_mean, s.static_mean);
  EXPECT_EQ(back->static_std, s.static_std);
  EXPECT_EQ(back->std_floor, s.std_floor);

  const std::string dir =
      testing::TempDir() + "/anyrig_feature_stats_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/stats.yaml";
  ASSERT_TRUE(SaveFeatureStats(path, s).ok());
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  Result<FeatureStats> loaded = LoadFeatureStats(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  EXPECT_EQ(loaded->dynamic_std, s.dynamic_std);
  Result<FeatureStats> missing = LoadFeatureStats(dir + "/nope.yaml");
  ASSERT_FALSE(missing.ok());
  ExpectContains(missing.status().message(), "nope.yaml");
  EXPECT_FALSE(SaveFeatureStats(dir + "/no/such/dir/stats.yaml", s).ok());
  EXPECT_FALSE(SaveFeatureStats(path, FeatureStats{}).ok());
  std::filesystem::remove_all(dir);
}

// Replaces the first occurrence of `from` in the YAML of `stats` and loads it.
Status LoadEdited(const std::string& from, const std::string& to,
                  const FeatureStats& stats = SomeStats()) {
  std::string yaml = FeatureStatsToYaml(stats);
  const size_t at = yaml.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at == std::string::npos) return Status::Ok();
  yaml.replace(at, from.size(), to);
  Result<FeatureStats> r = FeatureStatsFromYaml(yaml, "stats.yaml");
  return r.ok() ? Status::Ok() : r.status();
}

TEST(FeatureStatsTest, StrictLoadingNamesTheKey) {
  struct Case {
    std::string from, to, expected;
  };
  const std::vector<Case> cases = {
      {"version: 1", "version: 1\nextra: 3", "extra: unknown key"},
      {"dynamic:\n", "dynamic:\n  median: [1]\n", "dynamic.median: unknown key"},
      {"std_floor:", "floor:", "floor: unknown key"},
      {"format: anyrig-feature-stats", "format: something-else", "format: expected"},
      {"version: 1", "version: 2", "version: unsupported version 2"},
      {"mean: [", "mean: [1, ", "dynamic.mean: has 27 values, expected 26"},
      {"channels: [q0", "channels: [qq", "dynamic.channels[0]: expected 'q0'"},
      {"count: [", "count: {a: 1}\n  unused: [", "dynamic.unused: unknown key"},
      {"std_floor: 0.001", "std_floor: 0", "std_floor: must be positive"},
      {"std_floor: 0.001", "std_floor: .inf", "std_floor: expected a finite number"},
      {"version: 1", "version: [1", "stats.yaml:"},
  };
  for (const Case& c : cases) {
    const Status s = LoadEdited(c.from, c.to);
    ASSERT_FALSE(s.ok()) << c.to;
    ExpectContains(s.message(), c.expected);
    ExpectContains(s.message(), "stats.yaml");
  }
  // Bad values in place of the third std of the static block.
  FeatureStats marked = SomeStats();
  marked.static_std[2] = 12345.5;
  for (const char* bad : {"abc", "1.5x", "[1]"}) {
    const Status s = LoadEdited("12345.5", bad, marked);
    ASSERT_FALSE(s.ok()) << bad;
    ExpectContains(s.message(), "stats.yaml: static.std[2]: expected");
  }
  marked.static_std[2] = -1.0;
  const Status negative = LoadEdited("format:", "format:", marked);
  ASSERT_FALSE(negative.ok());
  ExpectContains(negative.message(), "static.std[2]: must be positive");
  // A missing block names it.
  std::string yaml = FeatureStatsToYaml(SomeStats());
  yaml = yaml.substr(0, yaml.find("static:"));
  Result<FeatureStats> r = FeatureStatsFromYaml(yaml, "stats.yaml");
  ASSERT_FALSE(r.ok());
  ExpectContains(r.status().message(), "static: missing key");
  // The static count list, a wrongly typed value.
  const Status s = LoadEdited("count: [", "count: [[1], ");
  ASSERT_FALSE(s.ok());
  ExpectContains(s.message(), "dynamic.count");
  EXPECT_FALSE(FeatureStatsFromYaml("[]", "x").ok());
  EXPECT_FALSE(FeatureStatsFromYaml("", "x").ok());
}

TEST(FeatureStatsTest, NormalizeDenormalizeAndMasks) {
  std::mt19937 rng(8);
  DynamicFeatures f = RandomFeatures(&rng, 9, 3);
  const std::vector<bool> mask{false, true, false};
  FeatureStatsAccumulator acc;
  ASSERT_TRUE(acc.AddClip(f, mask).ok());
  const FeatureStats stats = acc.Finish();

  DynamicFeatures n = f;
  ASSERT_TRUE(NormalizeDynamic(stats, mask, &n).ok());
  // Normalised by its own stats: every counted channel has mean 0 and std 1.
  FeatureStatsAccumulator again;
  ASSERT_TRUE(again.AddClip(n, mask).ok());
  const FeatureStats unit = again.Finish();
  for (int c = 0; c < kDynamicFeatureDim; ++c) {
    EXPECT_NEAR(unit.dynamic_mean[c], 0.0, 1e-12) << c;
    EXPECT_NEAR(unit.dynamic_std[c], 1.0, 1e-12) << c;
  }
  // Masked entries are zero: r off the root, t on the root and on joint 2.
  for (int t = 0; t < 9; ++t) {
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(n.at(t, 1)[kFeatureR + k], 0.0);
      EXPECT_EQ(n.at(t, 2)[kFeatureR + k], 0.0);
    }
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(n.at(t, 0)[kFeatureT + k], 0.0);
      EXPECT_EQ(n.at(t, 2)[kFeatureT + k], 0.0);
      EXPECT_NE(n.at(t, 1)[kFeatureT + k], 0.0);
    }
  }
  // The output layout normalises the same way as its dynamic channels.
  OutputFeatures out = DynamicToOutput(f);
  ASSERT_TRUE(NormalizeOutput(stats, mask, &out).ok());
  EXPECT_EQ(out.values, DynamicToOutput(n).values);
  ASSERT_TRUE(DenormalizeOutput(stats, mask, &out).ok());

  DynamicFeatures back = n;
  ASSERT_TRUE(DenormalizeDynamic(stats, mask, &back).ok());
  const OutputFeatures expected = DynamicToOutput(f);
  for (int t = 0; t < 9; ++t) {
    for (int j = 0; j < 3; ++j) {
      for (int c = 0; c < kDynamicFeatureDim; ++c) {
        const bool masked = (c >= kFeatureR && c < kFeatureR + 4 && j != 0) ||
                            (c >= kFeatureT && (j == 0 || !mask[j]));
        EXPECT_NEAR(back.at(t, j)[c], masked ? 0.0 : f.at(t, j)[c], 1e-12)
            << t << " " << j << " " << c;
      }
      for (int k = 0; k < kOutputFeatureDim; ++k) {
        const bool masked = (k >= kOutputR && k < kOutputR + 4 && j != 0) ||
                            (k >= kOutputT && k < kOutputT + 3 && (j == 0 || !mask[j]));
        EXPECT_NEAR(out.at(t, j)[k], masked ? 0.0 : expected.at(t, j)[k], 1e-12);
      }
    }
  }
  // An empty mask counts t on every non-root joint.
  DynamicFeatures all = f;
  ASSERT_TRUE(NormalizeDynamic(stats, {}, &all).ok());
  EXPECT_NE(all.at(0, 2)[kFeatureT], 0.0);
  EXPECT_EQ(all.at(0, 0)[kFeatureT], 0.0);

  EXPECT_FALSE(NormalizeDynamic(stats, {true}, &n).ok());
  EXPECT_FALSE(NormalizeOutput(stats, mask, &n).ok());  // 26 values per joint, not 14
  EXPECT_FALSE(NormalizeDynamic(FeatureStats{}, mask, &n).ok());
  EXPECT_FALSE(acc.AddClip(f, {true}).ok());
  EXPECT_FALSE(acc.AddClip(DynamicToOutput(f), mask).ok());
}

}  // namespace
}  // namespace anyrig
