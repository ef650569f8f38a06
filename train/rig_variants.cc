#include "train/rig_variants.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "skeleton/canonical.h"
#include "skeleton/describer.h"
#include "skeleton/kinematics.h"
#include "text/sentence_encoder.h"

namespace anyrig::train {
namespace {

uint64_t Fnv1a(const std::string& s, uint64_t h = 1469598103934665603ULL) {
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  return h;
}

// Vertical extent of the rest pose (End Sites included) and its lowest point.
void RestExtent(const Skeleton& s, double* lowest, double* extent) {
  const WorldMotion rest = RestPoseWorld(s);
  double lo = 1e300, hi = -1e300;
  for (const Eigen::Vector3d& p : rest.positions) lo = std::min(lo, p.y()), hi = std::max(hi, p.y());
  for (const Eigen::Vector3d& p : rest.end_sites) lo = std::min(lo, p.y()), hi = std::max(hi, p.y());
  *lowest = lo;
  *extent = hi - lo;
}

// 5th percentile over frames of each frame's lowest joint or End Site.
double LowPercentile(const Skeleton& s, const Motion& m) {
  const WorldMotion w = ForwardKinematics(s, m);
  std::vector<double> low(w.num_frames, 1e300);
  for (int t = 0; t < w.num_frames; ++t) {
    for (int j = 0; j < w.num_joints; ++j) low[t] = std::min(low[t], w.position(t, j).y());
    for (int e = 0; e < w.num_end_sites; ++e) {
      low[t] = std::min(low[t], w.end_sites[static_cast<size_t>(t) * w.num_end_sites + e].y());
    }
  }
  if (low.empty()) return 0;
  const size_t k = low.size() / 20;
  std::nth_element(low.begin(), low.begin() + k, low.end());
  return low[k];
}

// Sentence -> embedding: the corpus rigs' own, and each new sentence embedded alone, so a
// variant's embeddings never depend on what else was embedded in one batch (a resumed run,
// whose corpus comes from the cache, must build the same variants bit for bit).
class Embeddings {
 public:
  Embeddings(const Corpus& corpus, text::SentenceEncoder* encoder, int dim)
      : encoder_(encoder), dim_(dim) {
    for (const CorpusRig& r : corpus.rigs) {
      for (size_t j = 0; j < r.descriptions.size(); ++j) {
        known_.emplace(r.descriptions[j],
                       std::vector<float>(r.text.begin() + j * dim, r.text.begin() + (j + 1) * dim));
      }
    }
  }
  Result<std::vector<float>> Of(const std::vector<std::string>& sentences) {
    std::vector<float> out;
    for (const std::string& s : sentences) {
      auto found = known_.find(s);
      if (found == known_.end()) {
        auto e = encoder_->EmbedUncached({s});
        if (!e.ok()) return e.status();
        if (e->size() != static_cast<size_t>(dim_)) return Status::Error("embedding of an unexpected size");
        found = known_.emplace(s, std::move(e).value()).first;
      }
      out.insert(out.end(), found->second.begin(), found->second.end());
    }
    return out;
  }

 private:
  text::SentenceEncoder* encoder_;
  int dim_;
  std::map<std::string, std::vector<float>> known_;
};

// The describer's sentences for the variant's rest pose, their embeddings and the tensors.
Status DescribeVariant(VariantRig* v, const FeatureStats& stats, int text_dim,
                       Embeddings* embeddings) {
  CorpusRig& rig = v->rig;
  const WorldMotion rest = RestPoseWorld(rig.skeleton);
  auto descriptions = DescribeJoints(rig.skeleton, rest.positions, rest.end_sites);
  if (!descriptions.ok()) return descriptions.status().WithPrefix(rig.name);
  rig.descriptions.clear();
  for (const JointDescription& d : *descriptions) rig.descriptions.push_back(d.text);
  auto text = embeddings->Of(rig.descriptions);
  if (!text.ok()) return text.status().WithPrefix(rig.name);
  rig.text = std::move(text).value();
  auto tensors = pipeline::MakeRigTensors(rig, stats, text_dim);
  if (!tensors.ok()) return tensors.status();
  v->tensors = std::move(tensors).value();
  return Status::Ok();
}

Result<VariantRig> MakeVariant(const CorpusRig& base, int base_index, int k, uint64_t seed,
                               const FeatureStats& stats, int text_dim, Embeddings* embeddings) {
  const Skeleton& s = base.skeleton;
  const int J = s.num_joints();
  std::mt19937_64 rng(Fnv1a(base.key, seed * 1000003ULL + static_cast<uint64_t>(k)));
  std::uniform_real_distribution<double> log_factor(std::log(0.8), std::log(1.25));
  std::uniform_real_distribution<double> unit(0, 1);
  std::vector<double> f(J, 1.0);
  for (int j = 1; j < J; ++j) f[j] = std::exp(log_factor(rng));
  const auto pairs = FindSidePairs(s);
  for (const auto& [l, r] : pairs) f[r] = f[l];

  // odd k: joints inserted into limb bones (both ends sided), names maybe converted
  std::vector<double> insert_at(J, 0);  // fraction of the bone where the new joint sits
  bool rename = false;
  if (k % 2 == 1) {
    std::vector<bool> sided(J, false);
    for (const auto& [l, r] : pairs) sided[l] = sided[r] = true;
    for (int j = 1; j < J; ++j) {
      const bool eligible = sided[j] && sided[s.parents[j]] && s.offsets[j].norm() > 1e-9;
      const double u = unit(rng), at = 0.3 + 0.4 * unit(rng);
      if (eligible && u < 0.5) insert_at[j] = at;
    }
    rename = unit(rng) < 0.5;
  }
  const auto name_of = [&](int j) { return rename ? OtherSideConvention(s.names[j]) : s.names[j]; };

  VariantRig v;
  v.base = base_index;
  Skeleton& out = v.rig.skeleton;
  std::vector<int> index(J, -1);
  const std::vector<Channel> rotation = {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  const std::vector<Channel> position_rotation = {Channel::kXposition, Channel::kYposition,
                                                  Channel::kZposition, Channel::kZrotation,
                                                  Channel::kXrotation, Channel::kYrotation};
  for (int j = 0; j < J; ++j) {
    const int parent = j == 0 ? -1 : index[s.parents[j]];
    const Eigen::Vector3d offset = s.offsets[j] * f[j];
    if (insert_at[j] > 0) {
      out.names.push_back("Mid" + name_of(j));
      out.parents.push_back(parent);
      out.offsets.push_back(offset * insert_at[j]);
      out.channels.push_back(rotation);
      v.source_of.push_back(-1);
    }
    index[j] = out.num_joints();
    out.names.push_back(name_of(j));
    out.parents.push_back(insert_at[j] > 0 ? index[j] - 1 : parent);
    out.offsets.push_back(insert_at[j] > 0 ? Eigen::Vector3d(offset * (1 - insert_at[j])) : offset);
    // as the corpus cache has them: positions where the base carries t (and at the root)
    out.channels.push_back(base.animated[j] || j == 0 ? position_rotation : rotation);
    v.source_of.push_back(j);
  }
  for (EndSite e : s.end_sites) {
    e.offset *= f[e.parent];
    e.parent = index[e.parent];
    out.end_sites.push_back(e);
  }
  // names must stay unique (a converted name may meet an existing one)
  for (int j = 0; j < out.num_joints(); ++j) {
    while (std::count(out.names.begin(), out.names.end(), out.names[j]) > 1) out.names[j] += "_v";
  }
  // back to height 1, as canonical form has it
  double base_low, base_extent, low, extent;
  RestExtent(s, &base_low, &base_extent);
  RestExtent(out, &low, &extent);
  v.length_scale = base_extent > 1e-9 ? extent / base_extent : 1.0;
  for (Eigen::Vector3d& o : out.offsets) o /= v.length_scale;
  for (EndSite& e : out.end_sites) e.offset /= v.length_scale;
  RestExtent(out, &low, &extent);
  const double base_root = -base_low, root = -low;  // rest root height above the lowest point
  v.root_scale = base_root > 1e-6 && root > 1e-6 ? root / base_root : 1.0;
  Status valid = out.Validate();
  if (!valid.ok()) return valid.WithPrefix(base.name + " variant " + std::to_string(k));

  CorpusRig& rig = v.rig;
  rig.key = base.key + "/variant" + std::to_string(k);
  rig.name = base.name + " variant " + std::to_string(k);
  rig.species = base.species;
  rig.family = base.family;
  rig.height = base.height * v.length_scale;
  rig.cm_per_unit = base.cm_per_unit;
  rig.animated.assign(out.num_joints(), false);
  for (int j = 0; j < out.num_joints(); ++j) {
    if (v.source_of[j] >= 0) rig.animated[j] = base.animated[v.source_of[j]];
  }
  Status finished = DescribeVariant(&v, stats, text_dim, embeddings);
  if (!finished.ok()) return finished;
  return v;
}

// A motion of `base` -> the same local rotations on a shape variant: the root path scaled by
// root_scale, animated translations by length_scale, inserted joints at rest.
Motion CarryOntoShape(const CorpusRig& base, const VariantRig& shape, const Skeleton& vs,
                      const Motion& motion) {
  const Skeleton& s = base.skeleton;
  Motion m = Motion::RestPose(vs, motion.num_frames, motion.fps);
  for (int t = 0; t < motion.num_frames; ++t) {
    for (int k = 0; k < vs.num_joints(); ++k) {
      const int j = shape.source_of[k];
      if (j < 0) continue;  // an inserted joint stays at rest
      m.rotation(t, k) = motion.rotation(t, j);
      m.translation(t, k) =
          k == 0 ? Eigen::Vector3d(motion.translation(t, 0) * shape.root_scale)
                 : Eigen::Vector3d(vs.offsets[k] +
                                   (motion.translation(t, j) - s.offsets[j]) / shape.length_scale);
    }
  }
  return m;
}

// Reference-pose variant i of `base`: `shape` (or the base) in the canonical form an
// unprofiled rig gets with a frame of one of `clips` (the rig's own) as its reference pose.
Result<VariantRig> MakeReferenceVariant(const CorpusRig& base, int base_index, int i,
                                        const VariantRig* shape, const Corpus& corpus,
                                        const std::vector<int>& clips, uint64_t seed,
                                        const FeatureStats& stats, int text_dim,
                                        Embeddings* embeddings, bool standing) {
  std::mt19937_64 rng(Fnv1a(base.key, seed * 1000003ULL + 7777ULL + static_cast<uint64_t>(i)));
  const CorpusClip& clip =
      corpus.clips[clips[std::uniform_int_distribution<size_t>(0, clips.size() - 1)(rng)]];
  const bool first = std::uniform_real_distribution<double>(0, 1)(rng) < 0.5;
  const int any = std::uniform_int_distribution<int>(0, clip.frames() - 1)(rng);
  const int frame = first ? 0 : any;
  VariantRig v;
  if (shape != nullptr) {
    v = *shape;
  } else {
    v.base = base_index;
    v.rig = base;
    for (int j = 0; j < base.skeleton.num_joints(); ++j) v.source_of.push_back(j);
  }
  const Skeleton shape_rig = v.rig.skeleton;
  // one frame: its frame rate does not enter its pose; the standing intake takes the clip
  // (up to 200 frames: its pose is a mean)
  const int64_t frames = standing ? std::min<int64_t>(clip.frames(), 200) : 1;
  auto motion = FeaturesToMotion(base, clip.features.narrow(0, standing ? 0 : frame, frames), 20);
  if (!motion.ok()) return motion.status().WithPrefix(clip.file);
  RigProfile unprofiled = DefaultRigProfile();
  unprofiled.name = base.name + " reference variant " + std::to_string(i);
  unprofiled.motion_root = shape_rig.names[0];
  unprofiled.reference_pose.kind = standing ? ReferencePoseKind::kStanding : ReferencePoseKind::kFrame;
  unprofiled.reference_pose.frame = 0;
  // The standing intake keeps a profile's up axis (StandingIntake), and the base is canonical
  // (Y up): a clip lying down must not tip the variant over.
  if (standing) unprofiled.up = Eigen::Vector3d::UnitY();
  auto canonical =
      MakeCanonicalRig(shape_rig, CarryOntoShape(base, v, shape_rig, *motion), unprofiled);
  if (!canonical.ok()) return canonical.status().WithPrefix(clip.file + " frame " + std::to_string(frame));
  // one frame cannot show which translations are animated: the base's flags hold
  Skeleton& out = canonical->skeleton;
  for (int k = 1; k < out.num_joints(); ++k) {
    if (!v.rig.animated[k] || canonical->animated_translation[k]) continue;
    canonical->animated_translation[k] = true;
    out.channels[k].insert(out.channels[k].begin(),
                           {Channel::kXposition, Channel::kYposition, Channel::kZposition});
  }
  v.rig.skeleton = out;
  v.rig.key = base.key + "/reference" + std::to_string(i);
  v.rig.name = base.name + " reference variant " + std::to_string(i) + " (" + clip.file +
               (standing ? " standing" : " frame " + std::to_string(frame)) + ")";
  v.rig.height *= canonical->height;
  v.reference = std::move(canonical).value();
  Status finished = DescribeVariant(&v, stats, text_dim, embeddings);
  if (!finished.ok()) return finished;
  return v;
}

}  // namespace

std::string OtherSideConvention(const std::string& name) {
  const auto ends = [&](const std::string& suffix) {
    return name.size() > suffix.size() &&
           name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  if (ends("_L")) return "Left" + name.substr(0, name.size() - 2);
  if (ends("_R")) return "Right" + name.substr(0, name.size() - 2);
  if (name.rfind("Left", 0) == 0 && name.size() > 4) return name.substr(4) + "_L";
  if (name.rfind("Right", 0) == 0 && name.size() > 5) return name.substr(5) + "_R";
  return name;
}

Result<std::vector<std::vector<VariantRig>>> MakeVariantRigs(
    const Corpus& corpus, int per_rig, uint64_t seed, const FeatureStats& stats, int text_dim,
    text::SentenceEncoder* encoder, int reference_per_rig, const std::vector<int>& pose_clips,
    bool standing) {
  if (encoder == nullptr) return Status::Error("rig variants: no sentence encoder");
  std::vector<std::vector<VariantRig>> all(corpus.rigs.size());
  Embeddings embeddings(corpus, encoder, text_dim);
  for (size_t r = 0; r < corpus.rigs.size(); ++r) {
    for (int k = 0; k < per_rig; ++k) {
      auto v = MakeVariant(corpus.rigs[r], static_cast<int>(r), k, seed, stats, text_dim, &embeddings);
      if (!v.ok()) return v.status();
      all[r].push_back(std::move(v).value());
    }
    std::vector<int> clips;
    for (int c : pose_clips) {
      if (c >= 0 && c < static_cast<int>(corpus.clips.size()) && corpus.clips[c].rig == static_cast<int>(r) &&
          corpus.clips[c].frames() > 0) {
        clips.push_back(c);
      }
    }
    for (int i = 0; i < reference_per_rig && !clips.empty(); ++i) {
      const VariantRig* shape = per_rig > 0 ? &all[r][i % per_rig] : nullptr;
      auto v = MakeReferenceVariant(corpus.rigs[r], static_cast<int>(r), i, shape, corpus, clips,
                                    seed, stats, text_dim, &embeddings, standing);
      if (!v.ok()) return v.status();
      all[r].push_back(std::move(v).value());
    }
  }
  return all;
}

Result<torch::Tensor> VariantFeatures(const CorpusRig& base, const VariantRig& variant,
                                      const torch::Tensor& windows, double fps,
                                      const FeatureOptions& options) {
  const Skeleton& s = base.skeleton;
  // the shape variant: the motion is carried onto it first, then put in canonical form
  const Skeleton& vs = variant.reference ? variant.reference->source : variant.rig.skeleton;
  const Skeleton& final_rig = variant.rig.skeleton;
  const int64_t B = windows.size(0), T = windows.size(1), J = windows.size(2);
  if (windows.dim() != 4 || J != s.num_joints() || windows.size(3) != kDynamicFeatureDim) {
    return Status::Error(base.name + ": windows of shape " + std::to_string(windows.dim()) +
                         "-D do not fit the rig");
  }
  torch::Tensor result = torch::empty({B, T, final_rig.num_joints(), kDynamicFeatureDim}, torch::kFloat);
  FeatureExtractor extractor(options);
  DynamicFeatures out;
  for (int64_t b = 0; b < B; ++b) {
    auto motion = FeaturesToMotion(base, windows[b], fps);
    if (!motion.ok()) return motion.status();
    Motion m = CarryOntoShape(base, variant, vs, *motion);
    if (variant.reference) m = ToCanonical(*variant.reference, m, 0.0);
    const double shift = LowPercentile(s, *motion) - LowPercentile(final_rig, m);
    for (int t = 0; t < T; ++t) m.translation(t, 0).y() += shift;
    Status e = extractor.Extract(final_rig, m, &out);
    if (!e.ok()) return e.WithPrefix(variant.rig.name);
    std::copy(out.values.begin(), out.values.end(), result[b].data_ptr<float>());
  }
  return result;
}

}  // namespace anyrig::train
