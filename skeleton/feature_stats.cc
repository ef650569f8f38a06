#include "skeleton/feature_stats.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "skeleton/file_io.h"
#include "skeleton/yaml_error.h"

namespace anyrig {
namespace {

constexpr char kFormat[] = "anyrig-feature-stats";
constexpr int kVersion = 1;
const char* const kStaticNames[kStaticFeatureDim] = {"Xg0", "Xg1", "Xg2", "Xl0", "Xl1", "Xl2"};

bool IsRootChannel(int channel) { return channel >= kFeatureR && channel < kFeatureR + 4; }
bool IsTranslationChannel(int channel) { return channel >= kFeatureT && channel < kFeatureT + 3; }

// Whether `channel` of joint j carries a value (else it is zero by definition).
bool Counts(int channel, int joint, const std::vector<bool>& animated_translation) {
  if (IsRootChannel(channel)) return joint == 0;
  if (IsTranslationChannel(channel)) {
    return joint > 0 && (animated_translation.empty() || animated_translation[joint]);
  }
  return true;
}

// Dynamic channel of each output channel.
constexpr int kOutputToDynamic[kOutputFeatureDim] = {
    kFeatureQ,     kFeatureQ + 1, kFeatureQ + 2, kFeatureQ + 3, kFeatureQ + 4,
    kFeatureQ + 5, kFeatureT,     kFeatureT + 1, kFeatureT + 2, kFeatureR,
    kFeatureR + 1, kFeatureR + 2, kFeatureR + 3, kFeatureC};

Status CheckStatsShape(const FeatureStats& stats) {
  if (stats.dynamic_mean.size() != kDynamicFeatureDim ||
      stats.dynamic_std.size() != kDynamicFeatureDim) {
    return Status::Error("feature stats must hold 26 dynamic means and stds");
  }
  return Status::Ok();
}

// Normalises (or, with `inverse`, denormalises) every entry of a [T, J, dim] array whose
// channel map sends it to a dynamic channel.
Status Apply(const FeatureStats& stats, const std::vector<bool>& animated_translation,
             const int* channel_map, int dim, bool inverse, FrameJointArray* a) {
  if (Status s = CheckStatsShape(stats); !s.ok()) return s;
  if (a->dim != dim) {
    return Status::Error("features have " + std::to_string(a->dim) +
                         " values per joint, expected " + std::to_string(dim));
  }
  if (a->values.size() != static_cast<size_t>(a->num_frames) * a->num_joints * dim) {
    return Status::Error("feature array size does not match its frames x joints x dim");
  }
  if (!animated_translation.empty() &&
      static_cast<int>(animated_translation.size()) != a->num_joints) {
    return Status::Error("animated-translation mask has " +
                         std::to_string(animated_translation.size()) + " entries, features have " +
                         std::to_string(a->num_joints) + " joints");
  }
  for (int t = 0; t < a->num_frames; ++t) {
    for (int j = 0; j < a->num_joints; ++j) {
      double* v = a->at(t, j);
      for (int k = 0; k < dim; ++k) {
        const int c = channel_map[k];
        if (!Counts(c, j, animated_translation)) {
          v[k] = 0.0;
        } else if (inverse) {
          v[k] = v[k] * stats.dynamic_std[c] + stats.dynamic_mean[c];
        } else {
          v[k] = (v[k] - stats.dynamic_mean[c]) / stats.dynamic_std[c];
        }
      }
    }
  }
  return Status::Ok();
}

std::string FormatDouble(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof(buffer), "%.17g", v);
  return buffer;
}

void EmitNumbers(YAML::Emitter* out, const char* key, const std::vector<double>& values) {
  *out << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (double v : values) *out << FormatDouble(v);
  *out << YAML::EndSeq;
}

void EmitBlock(YAML::Emitter* out, const char* key, const std::vector<std::string>& names,
               const std::vector<double>& mean, const std::vector<double>& std,
               const std::vector<double>& count) {
  *out << YAML::Key << key << YAML::Value << YAML::BeginMap;
  *out << YAML::Key << "channels" << YAML::Value << YAML::Flow << names;
  EmitNumbers(out, "mean", mean);
  EmitNumbers(out, "std", std);
  EmitNumbers(out, "count", count);
  *out << YAML::EndMap;
}

// Strict YAML reading: every error names the dotted key.
class StrictReader {
 public:
  explicit StrictReader(std::string name) : name_(std::move(name)) {}

  Status Error(const std::string& key, const std::string& what) const {
    return Status::Error(name_ + ": " + key + ": " + what);
  }

  Status CheckKeys(const YAML::Node& map, const std::string& path,
                   const std::set<std::string>& allowed) const {
    const std::string where = path.empty() ? "top level" : path;
    if (!map.IsMap()) return Error(where, "expected a mapping");
    for (const auto& item : map) {
      const std::string key = item.first.Scalar();
      if (!allowed.count(key)) return Error(path.empty() ? key : path + "." + key, "unknown key");
    }
    for (const std::string& key : allowed) {
      if (!map[key]) return Error(path.empty() ? key : path + "." + key, "missing key");
    }
    return Status::Ok();
  }

  Result<double> Number(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) return Error(key, "expected a number");
    double value = 0.0;
    if (!YAML::convert<double>::decode(node, value) || !std::isfinite(value)) {
      return Error(key, "expected a finite number, got '" + node.Scalar() + "'");
    }
    return value;
  }

  Result<std::vector<double>> Numbers(const YAML::Node& node, const std::string& key,
                                      size_t size) const {
    if (!node.IsSequence())
      return Error(key, "expected a list of " + std::to_string(size) + " numbers");
    if (node.size() != size) {
      return Error(
          key, "has " + std::to_string(node.size()) + " values, expected " + std::to_string(size));
    }
    std::vector<double> out;
    for (size_t i = 0; i < size; ++i) {
      Result<double> v = Number(node[i], key + "[" + std::to_string(i) + "]");
      if (!v.ok()) return v.status();
      out.push_back(*v);
    }
    return out;
  }

  // Reads one channel block into mean/std/count after checking its channel names.
  Status Block(const YAML::Node& node, const std::string& key,
               const std::vector<std::string>& names, std::vector<double>* mean,
               std::vector<double>* std, std::vector<double>* count) const {
    if (Status s = CheckKeys(node, key, {"channels", "mean", "std", "count"}); !s.ok()) return s;
    const YAML::Node channels = node["channels"];
    if (!channels.IsSequence() || channels.size() != names.size()) {
      return Error(key + ".channels",
                   "expected the " + std::to_string(names.size()) + " channel names");
    }
    for (size_t i = 0; i < names.size(); ++i) {
      if (!channels[i].IsScalar() || channels[i].Scalar() != names[i]) {
        return Error(key + ".channels[" + std::to_string(i) + "]", "expected '" + names[i] + "'");
      }
    }
    Result<std::vector<double>> m = Numbers(node["mean"], key + ".mean", names.size());
    if (!m.ok()) return m.status();
    Result<std::vector<double>> s = Numbers(node["std"], key + ".std", names.size());
    if (!s.ok()) return s.status();
    Result<std::vector<double>> c = Numbers(node["count"], key + ".count", names.size());
    if (!c.ok()) return c.status();
    for (size_t i = 0; i < names.size(); ++i) {
      if (!((*s)[i] > 0.0))
        return Error(key + ".std[" + std::to_string(i) + "]", "must be positive");
      if ((*c)[i] < 0.0)
        return Error(key + ".count[" + std::to_string(i) + "]", "must not be negative");
    }
    *mean = std::move(*m);
    *std = std::move(*s);
    *count = std::move(*c);
    return Status::Ok();
  }

 private:
  std::string name_;
};

std::vector<std::string> DynamicNames() {
  std::vector<std::string> names;
  for (int c = 0; c < kDynamicFeatureDim; ++c) names.push_back(DynamicChannelName(c));
  return names;
}

std::vector<std::string> StaticNames() { return {kStaticNames, kStaticNames + kStaticFeatureDim}; }

}  // namespace

void FeatureStatsAccumulator::Moments::Merge(const Moments& other) {
  if (other.count == 0.0) return;
  if (count == 0.0) {
    *this = other;
    return;
  }
  const double total = count + other.count;
  const double delta = other.mean - mean;
  mean += delta * (other.count / total);
  m2 += other.m2 + delta * delta * (count * other.count / total);
  count = total;
}

FeatureStatsAccumulator::FeatureStatsAccumulator()
    : dynamic_(kDynamicFeatureDim), static_(kStaticFeatureDim) {}

Status FeatureStatsAccumulator::AddClip(const DynamicFeatures& f,
                                        const std::vector<bool>& animated_translation) {
  if (f.dim != kDynamicFeatureDim) {
    return Status::Error("features have " + std::to_string(f.dim) +
                         " values per joint, expected 26");
  }
  if (f.values.size() != static_cast<size_t>(f.num_frames) * f.num_joints * kDynamicFeatureDim) {
    return Status::Error("feature array size does not match its frames x joints x 26");
  }
  if (static_cast<int>(animated_translation.size()) != f.num_joints) {
    return Status::Error("animated-translation mask has " +
                         std::to_string(animated_translation.size()) + " entries, features have " +
                         std::to_string(f.num_joints) + " joints");
  }
  // Two passes over the clip (mean, then squared deviations), merged into the totals.
  double count[kDynamicFeatureDim] = {}, sum[kDynamicFeatureDim] = {}, m2[kDynamicFeatureDim] = {};
  for (int t = 0; t < f.num_frames; ++t) {
    for (int j = 0; j < f.num_joints; ++j) {
      const double* v = f.at(t, j);
      for (int c = 0; c < kDynamicFeatureDim; ++c) {
        if (!Counts(c, j, animated_translation)) continue;
        count[c] += 1.0;
        sum[c] += v[c];
      }
    }
  }
  double mean[kDynamicFeatureDim];
  for (int c = 0; c < kDynamicFeatureDim; ++c) mean[c] = count[c] > 0.0 ? sum[c] / count[c] : 0.0;
  for (int t = 0; t < f.num_frames; ++t) {
    for (int j = 0; j < f.num_joints; ++j) {
      const double* v = f.at(t, j);
      for (int c = 0; c < kDynamicFeatureDim; ++c) {
        if (!Counts(c, j, animated_translation)) continue;
        const double d = v[c] - mean[c];
        m2[c] += d * d;
      }
    }
  }
  for (int c = 0; c < kDynamicFeatureDim; ++c) dynamic_[c].Merge({count[c], mean[c], m2[c]});
  return Status::Ok();
}

void FeatureStatsAccumulator::AddRig(const StaticFeatures& rig) {
  for (int c = 0; c < kStaticFeatureDim; ++c) {
    const std::vector<double>& source = c < 3 ? rig.global_position : rig.local_offset;
    const int k = c % 3;
    Moments m;
    m.count = rig.num_joints;
    if (m.count == 0) continue;
    double sum = 0.0;
    for (int j = 0; j < rig.num_joints; ++j) sum += source[3 * j + k];
    m.mean = sum / m.count;
    for (int j = 0; j < rig.num_joints; ++j) {
      const double d = source[3 * j + k] - m.mean;
      m.m2 += d * d;
    }
    static_[c].Merge(m);
  }
}

void FeatureStatsAccumulator::Merge(const FeatureStatsAccumulator& other) {
  for (int c = 0; c < kDynamicFeatureDim; ++c) dynamic_[c].Merge(other.dynamic_[c]);
  for (int c = 0; c < kStaticFeatureDim; ++c) static_[c].Merge(other.static_[c]);
}

FeatureStats FeatureStatsAccumulator::Finish(const FeatureStatsOptions& options) const {
  FeatureStats stats;
  stats.std_floor = options.std_floor;
  auto finish = [&](const std::vector<Moments>& moments, std::vector<double>* mean,
                    std::vector<double>* std, std::vector<double>* count) {
    for (const Moments& m : moments) {
      count->push_back(m.count);
      if (m.count == 0.0) {
        mean->push_back(0.0);
        std->push_back(1.0);
      } else {
        mean->push_back(m.mean);
        std->push_back(std::max(options.std_floor, std::sqrt(m.m2 / m.count)));
      }
    }
  };
  finish(dynamic_, &stats.dynamic_mean, &stats.dynamic_std, &stats.dynamic_count);
  finish(static_, &stats.static_mean, &stats.static_std, &stats.static_count);
  return stats;
}

std::string FeatureStatsToYaml(const FeatureStats& stats) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << kFormat;
  out << YAML::Key << "version" << YAML::Value << kVersion;
  out << YAML::Key << "std_floor" << YAML::Value << FormatDouble(stats.std_floor);
  EmitBlock(&out, "dynamic", DynamicNames(), stats.dynamic_mean, stats.dynamic_std,
            stats.dynamic_count);
  EmitBlock(&out, "static", StaticNames(), stats.static_mean, stats.static_std, stats.static_count);
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

Result<FeatureStats> FeatureStatsFromYaml(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return Status::Error(name + ":" + std::to_string(e.mark.line + 1) + ": invalid YAML: " + YamlErrorText(e));
  }
  const StrictReader reader(name);
  if (Status s =
          reader.CheckKeys(root, "", {"format", "version", "std_floor", "dynamic", "static"});
      !s.ok()) {
    return s;
  }
  if (!root["format"].IsScalar() || root["format"].Scalar() != kFormat) {
    return reader.Error("format", std::string("expected '") + kFormat + "'");
  }
  Result<double> version = reader.Number(root["version"], "version");
  if (!version.ok()) return version.status();
  if (*version != kVersion) {
    return reader.Error("version", "unsupported version " + root["version"].Scalar() +
                                       " (this build reads " + std::to_string(kVersion) + ")");
  }
  FeatureStats stats;
  Result<double> floor = reader.Number(root["std_floor"], "std_floor");
  if (!floor.ok()) return floor.status();
  if (!(*floor > 0.0)) return reader.Error("std_floor", "must be positive");
  stats.std_floor = *floor;
  if (Status s = reader.Block(root["dynamic"], "dynamic", DynamicNames(), &stats.dynamic_mean,
                              &stats.dynamic_std, &stats.dynamic_count);
      !s.ok()) {
    return s;
  }
  if (Status s = reader.Block(root["static"], "static", StaticNames(), &stats.static_mean,
                              &stats.static_std, &stats.static_count);
      !s.ok()) {
    return s;
  }
  return stats;
}

Status SaveFeatureStats(const std::string& path, const FeatureStats& stats) {
  if (Status s = CheckStatsShape(stats); !s.ok()) return s.WithPrefix(path);
  if (stats.static_mean.size() != kStaticFeatureDim ||
      stats.static_std.size() != kStaticFeatureDim ||
      stats.dynamic_count.size() != kDynamicFeatureDim ||
      stats.static_count.size() != kStaticFeatureDim) {
    return Status::Error(path + ": feature stats arrays have the wrong sizes");
  }
  return WriteFileAtomically(path, FeatureStatsToYaml(stats));
}

Result<FeatureStats> LoadFeatureStats(const std::string& path) {
  Result<std::string> text = ReadWholeFile(path);
  if (!text.ok()) return text.status();
  return FeatureStatsFromYaml(*text, path);
}

Status NormalizeDynamic(const FeatureStats& stats, const std::vector<bool>& animated_translation,
                        DynamicFeatures* features) {
  static constexpr int kIdentity[kDynamicFeatureDim] = {
      0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25};
  return Apply(stats, animated_translation, kIdentity, kDynamicFeatureDim, false, features);
}

Status DenormalizeDynamic(const FeatureStats& stats, const std::vector<bool>& animated_translation,
                          DynamicFeatures* features) {
  static constexpr int kIdentity[kDynamicFeatureDim] = {
      0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25};
  return Apply(stats, animated_translation, kIdentity, kDynamicFeatureDim, true, features);
}

Status NormalizeOutput(const FeatureStats& stats, const std::vector<bool>& animated_translation,
                       OutputFeatures* features) {
  return Apply(stats, animated_translation, kOutputToDynamic, kOutputFeatureDim, false, features);
}

Status DenormalizeOutput(const FeatureStats& stats, const std::vector<bool>& animated_translation,
                         OutputFeatures* features) {
  return Apply(stats, animated_translation, kOutputToDynamic, kOutputFeatureDim, true, features);
}

Result<std::vector<double>> NormalizedStaticInput(const FeatureStats& stats,
                                                  const StaticFeatures& rig) {
  if (stats.static_mean.size() != kStaticFeatureDim ||
      stats.static_std.size() != kStaticFeatureDim) {
    return Status::Error("feature stats must hold 6 static means and stds");
  }
  if (rig.global_position.size() != 3 * static_cast<size_t>(rig.num_joints) ||
      rig.local_offset.size() != 3 * static_cast<size_t>(rig.num_joints)) {
    return Status::Error("static features do not hold 3 values per joint");
  }
  std::vector<double> out(static_cast<size_t>(rig.num_joints) * kStaticFeatureDim);
  for (int j = 0; j < rig.num_joints; ++j) {
    for (int c = 0; c < kStaticFeatureDim; ++c) {
      const double v = c < 3 ? rig.global_position[3 * j + c] : rig.local_offset[3 * j + c - 3];
      out[static_cast<size_t>(j) * kStaticFeatureDim + c] =
          (v - stats.static_mean[c]) / stats.static_std[c];
    }
  }
  return out;
}

}  // namespace anyrig
