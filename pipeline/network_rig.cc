#include "pipeline/network_rig.h"

#include <sys/stat.h>

#include <cmath>
#include <sstream>

#include "skeleton/describer.h"
#include "skeleton/features.h"
#include "skeleton/kinematics.h"
#include "text/sentence_encoder.h"
#include "tokenizer/hdf5_io.h"

namespace anyrig::pipeline {
namespace {

std::string Dirname(const std::string& path) {
  const size_t slash = path.rfind('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

}  // namespace

std::string RigKey(const Skeleton& s) {
  std::ostringstream out;
  for (int j = 0; j < s.num_joints(); ++j) {
    out << s.names[j] << ':' << s.parents[j];
    if (j > 0) {
      for (int a = 0; a < 3; ++a) out << ',' << std::lround(s.offsets[j][a] * 1000.0);
    }
    out << ';';
  }
  const std::string text = out.str();
  return tokenizer::HexDigest(text.data(), text.size());
}

std::string DefaultProfilesDir() { return std::string(ANYRIG_SOURCE_DIR) + "/configs/rigs"; }

RigProfile ChooseRigProfile(const std::vector<RigProfile>& profiles, const Skeleton& skeleton,
                            const std::string& name) {
  if (!name.empty()) {
    const RigProfile* p = FindRigProfileByName(profiles, name);
    if (p != nullptr && p->Matches(skeleton)) return *p;
  }
  const RigProfile* p = FindRigProfile(profiles, skeleton);
  return p != nullptr ? *p : DefaultRigProfile();
}

std::string DescriptionOverridesFor(const std::string& bvh_path) {
  struct stat st;
  const bool bvh = bvh_path.size() > 4 && bvh_path.substr(bvh_path.size() - 4) == ".bvh";
  const std::string beside = (bvh ? bvh_path.substr(0, bvh_path.size() - 4) : bvh_path) + ".joints.yaml";
  if (stat(beside.c_str(), &st) == 0) return beside;
  const std::string folder = Dirname(bvh_path) + "/joints.yaml";
  if (stat(folder.c_str(), &st) == 0) return folder;
  return "";
}

Result<NetworkRig> PrepareRig(const CanonicalRig& canonical, const std::string& name,
                              const std::string& family, text::SentenceEncoder* encoder,
                              const std::string& descriptions_yaml) {
  NetworkRig rig;
  rig.skeleton = canonical.skeleton;
  rig.key = RigKey(rig.skeleton);
  rig.name = name;
  rig.family = family;
  rig.height = canonical.height;
  rig.cm_per_unit = canonical.cm_per_unit;
  const int J = rig.skeleton.num_joints();
  rig.animated.assign(J, false);
  for (int j = 1; j < J; ++j) rig.animated[j] = rig.skeleton.HasPositionChannels(j);
  const WorldMotion rest = RestPoseWorld(rig.skeleton);
  auto descriptions = DescribeJoints(rig.skeleton, rest.positions, rest.end_sites);
  if (!descriptions.ok()) return descriptions.status().WithPrefix(name + ": joint descriptions");
  if (!descriptions_yaml.empty()) {
    auto overrides = ReadDescriptionOverridesFile(descriptions_yaml);
    if (!overrides.ok()) return overrides.status();
    Status s = ApplyDescriptionOverrides(*overrides, rig.skeleton, &*descriptions);
    if (!s.ok()) return s;
  }
  for (const JointDescription& d : *descriptions) rig.descriptions.push_back(d.text);
  if (encoder == nullptr) return Status::Error("no sentence encoder for the joint descriptions");
  auto text = encoder->Embed(rig.descriptions);
  if (!text.ok()) return text.status().WithPrefix(name + ": embedding joint descriptions");
  rig.text = std::move(text).value();
  return rig;
}

Result<tokenizer::RigTensors> MakeRigTensors(const NetworkRig& rig, const FeatureStats& stats,
                                             int text_dim) {
  const StaticFeatures s = ComputeStaticFeatures(rig.skeleton);
  auto input = NormalizedStaticInput(stats, s);
  if (!input.ok()) return input.status();
  std::vector<double> offsets;
  for (const Eigen::Vector3d& o : rig.skeleton.offsets) offsets.insert(offsets.end(), {o.x(), o.y(), o.z()});
  if (rig.text.size() != static_cast<size_t>(rig.skeleton.num_joints()) * text_dim) {
    return Status::Error(rig.name + ": joint embeddings of size " + std::to_string(rig.text.size()) +
                         ", expected " + std::to_string(rig.skeleton.num_joints() * text_dim));
  }
  return tokenizer::MakeRigTensors(rig.skeleton.parents, offsets, rig.animated, s.edge_source,
                                   s.edge_target, s.edge_features, *input, rig.text, text_dim);
}

}  // namespace anyrig::pipeline
