#include "pipeline/motion_codec.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "skeleton/bvh.h"
#include "skeleton/resample.h"
#include "skeleton/scene_file.h"
#include "text/sentence_encoder.h"

namespace anyrig::pipeline {

using torch::indexing::Slice;

std::string DefaultTokenizerPath() {
  if (const char* env = std::getenv("ANYRIG_TOKENIZER"); env != nullptr && *env != '\0') return env;
  return std::string(ANYRIG_SOURCE_DIR) + "/models/tokenizer.h5";
}

Result<std::unique_ptr<MotionCodec>> MotionCodec::Load(const std::string& model_path,
                                                       text::SentenceEncoder* encoder,
                                                       const std::string& profiles_dir) {
  auto model = tokenizer::LoadTokenizerModel(model_path);
  if (!model.ok()) return model.status();
  auto profiles = LoadRigProfiles(profiles_dir.empty() ? DefaultProfilesDir() : profiles_dir);
  if (!profiles.ok()) return profiles.status();
  (*model)->network->eval();
  return std::make_unique<MotionCodec>(std::move(model).value(), encoder, std::move(profiles).value());
}

MotionCodec::MotionCodec(std::unique_ptr<tokenizer::TokenizerModel> model,
                         text::SentenceEncoder* encoder, std::vector<RigProfile> profiles)
    : model_(std::move(model)), encoder_(encoder), profiles_(std::move(profiles)) {
  model_hash_ = model_->Hash();
}

double ClipBytes(int64_t frames, int joints, double source_fps, double model_fps) {
  // Measured on a 100k-frame, 22-joint clip at 30 fps (1.37 GB peak): the source motion and its
  // copy (~120 bytes per frame and joint), and per frame at the model fps the resampled and
  // canonical motion, the 26-D features in double and their float tensors (~700 bytes).
  const double model_frames = source_fps > 0 ? frames * model_fps / source_fps : frames;
  return static_cast<double>(joints) * (120.0 * frames + 700.0 * model_frames) + 150e6;
}

double MaxClipBytes() {
  const char* gb = std::getenv("ANYRIG_MAX_CLIP_GB");
  char* end = nullptr;
  const double value = gb ? std::strtod(gb, &end) : 0;
  return (gb && end != gb && value > 0) ? value * 1e9 : 4e9;
}

Result<PreparedRig> MotionCodec::PrepareRig(const std::string& path, const std::string& clip) const {
  std::string note;
  auto file = ReadMotionFile(path, clip, &note);
  if (!file.ok()) return file.status();
  auto rig = PrepareRig(file->skeleton, file->motion, path, DescriptionOverridesFor(path));
  if (rig.ok()) rig->read_note = note;
  return rig;
}

RigProfile MotionCodec::ProfileFor(const Skeleton& skeleton) const {
  const RigProfile profile = ChooseRigProfile(profiles_, skeleton);
  return model_->config().data.reference == "standing" ? StandingIntake(profile) : profile;
}

Result<PreparedRig> MotionCodec::PrepareRig(const Skeleton& skeleton, const Motion& motion,
                                            const std::string& name,
                                            const std::string& descriptions_yaml) const {
  return PrepareRig(skeleton, motion, name, descriptions_yaml, ProfileFor(skeleton));
}

Result<PreparedRig> MotionCodec::PrepareRig(const Skeleton& skeleton, const Motion& motion,
                                            const std::string& name,
                                            const std::string& descriptions_yaml,
                                            const RigProfile& profile) const {
  auto canonical = MakeCanonicalRig(skeleton, motion, profile);
  if (!canonical.ok()) return canonical.status().WithPrefix(name + ": canonical form");
  for (const std::string& w : canonical->warnings) std::cerr << "warning: " << name << ": " << w << "\n";
  PreparedRig out;
  out.name = name;
  out.source = skeleton;
  out.canonical = std::move(canonical).value();
  out.ground_level = EstimateGroundLevel(out.canonical, motion);
  auto rig = pipeline::PrepareRig(out.canonical, name, "", encoder_, descriptions_yaml);
  if (!rig.ok()) return rig.status();
  out.rig = std::move(rig).value();
  auto tensors = MakeRigTensors(out.rig, model_->stats(), model_->config().model.text_dim);
  if (!tensors.ok()) return tensors.status().WithPrefix(name);
  out.tensors = std::move(tensors).value();
  out.hash = out.rig.key;
  return out;
}

Result<PreparedClip> MotionCodec::PrepareClip(const std::string& path, const std::string& clip) const {
  std::string note;
  auto file = ReadMotionFile(path, clip, &note);
  if (!file.ok()) return file.status();
  auto prepared = PrepareClip(file->skeleton, file->motion, path, DescriptionOverridesFor(path));
  if (prepared.ok()) prepared->target.read_note = note;
  return prepared;
}

Result<PreparedClip> MotionCodec::PrepareClip(const Skeleton& skeleton, const Motion& motion,
                                              const std::string& name,
                                              const std::string& descriptions_yaml) const {
  if (motion.num_frames < 2) {
    return Status::Error(name + ": " + std::to_string(motion.num_frames) +
                         " frame(s) of motion; the tokenizer needs at least 2");
  }
  const tokenizer::DataConfig& data = model_->config().data;
  const double limit = MaxClipBytes();
  const double need = ClipBytes(motion.num_frames, skeleton.num_joints(), motion.fps, data.fps);
  if (need > limit) {
    int64_t fits = motion.num_frames;
    while (fits > 2 && ClipBytes(fits, skeleton.num_joints(), motion.fps, data.fps) > limit) fits = fits * 9 / 10;
    std::ostringstream msg;
    msg.precision(3);
    msg << name << ": " << motion.num_frames << " frames x " << skeleton.num_joints()
        << " joints would take about " << need / 1e9 << " GB to prepare in one piece, more than "
        << "the limit of " << limit / 1e9 << " GB ($ANYRIG_MAX_CLIP_GB): split it into clips of "
        << "at most " << fits << " frames";
    return Status::Error(msg.str());
  }
  // Model-rate frames that cover the whole clip, so every source frame comes back.
  auto resampled =
      ResampleMotion(motion, data.fps, CoveringFrames(motion.num_frames, motion.fps, data.fps));
  if (!resampled.ok()) return resampled.status().WithPrefix(name);
  FeatureOptions options;
  options.contact_height = data.contact_height;
  options.contact_speed = data.contact_speed;
  auto features = EncodeClip(skeleton, *resampled, ProfileFor(skeleton), name, options);
  if (!features.ok()) return features.status();
  for (const std::string& w : features->rig.warnings) std::cerr << "warning: " << name << ": " << w << "\n";
  PreparedClip clip;
  clip.source_motion = motion;
  clip.source_fps = motion.fps;
  clip.features = std::move(features).value();
  PreparedRig& t = clip.target;
  t.name = name;
  t.source = skeleton;
  t.canonical = clip.features.rig;
  t.ground_level = clip.features.ground_level;
  auto rig = pipeline::PrepareRig(t.canonical, name, "", encoder_, descriptions_yaml);
  if (!rig.ok()) return rig.status();
  t.rig = std::move(rig).value();
  auto tensors = MakeRigTensors(t.rig, model_->stats(), model_->config().model.text_dim);
  if (!tensors.ok()) return tensors.status().WithPrefix(name);
  t.tensors = std::move(tensors).value();
  t.hash = t.rig.key;
  return clip;
}

std::vector<std::pair<int, int>> MotionCodec::Windows(int frames) const {
  const int window = model_->config().data.window;
  const int overlap = model_->config().data.overlap;
  std::vector<std::pair<int, int>> out;
  if (frames <= window) return {{0, frames}};
  const int stride = window - overlap;
  int start = 0;
  for (; start + window < frames; start += stride) out.push_back({start, window});
  out.push_back({frames - window, window});
  return out;
}

int MotionCodec::WindowsPerBatch(int joints) const {
  // about 8 windows of a 24-joint rig per batch; a rig of 200 joints or more goes one window
  // at a time, as memory then needs
  constexpr int64_t kJointFramesPerBatch = 8 * 64 * 24;
  const int64_t window_joint_frames =
      std::max<int64_t>(1, static_cast<int64_t>(joints) * model_->config().data.window);
  return static_cast<int>(std::clamp<int64_t>(kJointFramesPerBatch / window_joint_frames, 1, 8));
}

void MotionCodec::ForEachWindowBatch(size_t windows, int joints,
                                     const std::function<void(size_t, size_t)>& fn) const {
  const size_t per_batch = WindowsPerBatch(joints);
  for (size_t first = 0; first < windows; first += per_batch) {
    fn(first, std::min(per_batch, windows - first));
  }
}

namespace {
// Windows first .. first + count of input [1, Tp, J, C] as one batch [count, len, J, C] (all
// windows of a clip have the same length when there are several).
torch::Tensor StackWindows(const torch::Tensor& input,
                           const std::vector<std::pair<int, int>>& windows, size_t first,
                           size_t count) {
  if (count == 1) return input.narrow(1, windows[first].first, windows[first].second);
  std::vector<torch::Tensor> parts;
  for (size_t k = first; k < first + count; ++k) {
    parts.push_back(input[0].narrow(0, windows[k].first, windows[k].second));
  }
  return torch::stack(parts);
}

torch::Tensor FeatureTensor(const DynamicFeatures& f) {
  std::vector<float> values(f.values.begin(), f.values.end());
  return torch::tensor(values).view({f.num_frames, f.num_joints, kDynamicFeatureDim});
}
}  // namespace

MotionCodec::EncodedWindows MotionCodec::EncodeWindows(
    const torch::Tensor& input, const std::vector<std::pair<int, int>>& windows, size_t first,
    size_t count, const tokenizer::RigTensors& rig) const {
  EncodedWindows out;
  out.latents = model_->network->Encode(StackWindows(input, windows, first, count), rig).latent;
  if (model_->config().bottleneck.kind == "rvq") {
    const int64_t B = static_cast<int64_t>(count), n = out.latents.size(1);
    const int Q = model_->config().bottleneck.layers;
    auto q = model_->network->quantizer()->forward(out.latents.reshape({B * n, -1}), Q, false);
    out.latents = q.quantized.view({B, n, -1});
    out.ids = q.ids.view({B, n, Q});
  }
  return out;
}

torch::Tensor MotionCodec::PaddedInput(const torch::Tensor& features,
                                       const tokenizer::RigTensors& rig, int* padded_frames) const {
  const int ds = model_->config().bottleneck.downsample;
  const int T = static_cast<int>(features.size(0)), padded = (T + ds - 1) / ds * ds;
  torch::Tensor raw = features;
  if (padded > T) {  // hold the last frame
    raw = torch::cat({raw, raw.narrow(0, T - 1, 1).expand({padded - T, raw.size(1), raw.size(2)})});
  }
  *padded_frames = padded;
  return model_->NormalizeInput(raw.unsqueeze(0), rig);  // [1, Tp, J, 26]
}

torch::Tensor MotionCodec::Blend(const std::vector<torch::Tensor>& outputs,
                                 const std::vector<std::pair<int, int>>& windows, int frames) const {
  const int64_t J = outputs[0].size(1), D = outputs[0].size(2);
  torch::Tensor sum = torch::zeros({frames, J, D});
  torch::Tensor weight = torch::zeros({frames, 1, 1});
  for (size_t k = 0; k < windows.size(); ++k) {
    const auto [s, len] = windows[k];
    const int e = s + len;
    std::vector<float> w(len, 1.0f);
    if (k > 0) {
      const int prev_end = windows[k - 1].first + windows[k - 1].second;
      for (int f = s; f < std::min(prev_end, e); ++f) {
        w[f - s] = std::min(w[f - s], static_cast<float>(f - s + 1) / (prev_end - s + 1));
      }
    }
    if (k + 1 < windows.size()) {
      const int next = windows[k + 1].first;
      for (int f = std::max(next, s); f < e; ++f) {
        w[f - s] = std::min(w[f - s], static_cast<float>(e - f) / (e - next + 1));
      }
    }
    const torch::Tensor wt = torch::tensor(w).view({len, 1, 1});
    sum.narrow(0, s, len).add_(outputs[k] * wt);
    weight.narrow(0, s, len).add_(wt);
  }
  return sum / weight;
}

Result<torch::Tensor> MotionCodec::Tokenize(const PreparedClip& clip) const {
  return TokenizeFeatures(FeatureTensor(clip.features.features), clip.target.tensors);
}

Result<torch::Tensor> MotionCodec::TokenizeFeatures(const torch::Tensor& features,
                                                    const tokenizer::RigTensors& rig) const {
  if (model_->config().bottleneck.kind != "rvq") {
    return Status::Error("this model has a VAE bottleneck: it makes no tokens");
  }
  if (features.dim() != 3 || features.size(0) < 1 || features.size(1) != rig.num_joints ||
      features.size(2) != kDynamicFeatureDim) {
    return Status::Error("features: expected [T >= 1, " + std::to_string(rig.num_joints) + ", " +
                         std::to_string(kDynamicFeatureDim) + "]");
  }
  torch::NoGradGuard no_grad;
  int frames = 0;
  const torch::Tensor input = PaddedInput(features, rig, &frames);
  const int ds = model_->config().bottleneck.downsample;
  const auto windows = Windows(frames);
  const int Q = model_->config().bottleneck.layers;
  torch::Tensor tokens = torch::zeros({frames / ds, Q}, torch::kInt);
  const auto mid = [&](size_t a) {  // ownership boundary between windows a and a + 1
    const int m = (windows[a + 1].first + windows[a].first + windows[a].second) / 2;
    return m / ds * ds;
  };
  ForEachWindowBatch(windows.size(), rig.num_joints, [&](size_t first, size_t count) {
    const torch::Tensor ids = EncodeWindows(input, windows, first, count, rig).ids.to(torch::kInt);
    for (size_t k = first; k < first + count; ++k) {
      const int s = windows[k].first;
      const int own_start = k == 0 ? 0 : mid(k - 1);
      const int own_end = k + 1 == windows.size() ? frames : mid(k);
      const int a = (own_start - s) / ds, b = (own_end - s) / ds;
      tokens.narrow(0, own_start / ds, b - a).copy_(ids[k - first].narrow(0, a, b - a));
    }
  });
  return tokens;
}

torch::Tensor MotionCodec::TokenLatents(const torch::Tensor& tokens) const {
  torch::NoGradGuard no_grad;
  return model_->network->quantizer()->Lookup(tokens.to(torch::kLong),
                                              model_->config().bottleneck.layers);
}

Result<torch::Tensor> MotionCodec::DecodeTokens(const torch::Tensor& tokens,
                                                const PreparedRig& target) const {
  if (model_->config().bottleneck.kind != "rvq") {
    return Status::Error("this model has a VAE bottleneck: it reads no tokens");
  }
  const int Q = model_->config().bottleneck.layers, K = model_->config().bottleneck.codebook_size;
  if (tokens.dim() != 2 || tokens.size(1) != Q || tokens.size(0) < 1) {
    return Status::Error("tokens: expected [N >= 1, " + std::to_string(Q) + "], got " +
                         std::to_string(tokens.dim()) + "-D");
  }
  const int64_t lo = tokens.min().item<int64_t>(), hi = tokens.max().item<int64_t>();
  if (lo < 0 || hi >= K) {
    return Status::Error("token ids out of range: found " + std::to_string(lo) + ".." +
                         std::to_string(hi) + ", the model has " + std::to_string(K) +
                         " codes per layer");
  }
  torch::NoGradGuard no_grad;
  const int ds = model_->config().bottleneck.downsample;
  const int frames = static_cast<int>(tokens.size(0)) * ds;
  const auto windows = Windows(frames);
  std::vector<torch::Tensor> outputs;
  ForEachWindowBatch(windows.size(), target.tensors.num_joints, [&](size_t first, size_t count) {
    std::vector<torch::Tensor> latents;
    for (size_t k = first; k < first + count; ++k) {
      const auto [s, len] = windows[k];
      latents.push_back(model_->network->quantizer()->Lookup(
          tokens.narrow(0, s / ds, len / ds).to(torch::kLong), Q));
    }
    const torch::Tensor decoded = model_->network->Decode(torch::stack(latents), target.tensors);
    for (size_t k = 0; k < count; ++k) outputs.push_back(decoded[k]);
  });
  return model_->DenormalizeOutput(Blend(outputs, windows, frames).unsqueeze(0), target.tensors)
      .squeeze(0);
}

torch::Tensor MotionCodec::ReconstructFeatures(const PreparedClip& clip,
                                               const PreparedRig& target) const {
  torch::NoGradGuard no_grad;
  int frames = 0;
  const torch::Tensor input =
      PaddedInput(FeatureTensor(clip.features.features), clip.target.tensors, &frames);
  const auto windows = Windows(frames);
  std::vector<torch::Tensor> outputs;
  const int joints = std::max(clip.target.tensors.num_joints, target.tensors.num_joints);
  ForEachWindowBatch(windows.size(), joints, [&](size_t first, size_t count) {
    const torch::Tensor z =
        EncodeWindows(input, windows, first, count, clip.target.tensors).latents;
    const torch::Tensor decoded = model_->network->Decode(z, target.tensors);
    for (size_t k = 0; k < count; ++k) outputs.push_back(decoded[k]);
  });
  const torch::Tensor blended = Blend(outputs, windows, frames).narrow(0, 0, clip.features.features.num_frames);
  return model_->DenormalizeOutput(blended.unsqueeze(0), target.tensors).squeeze(0);
}

namespace {
OutputFeatures ToOutputFeatures(const torch::Tensor& output, double fps) {
  const torch::Tensor t = output.to(torch::kDouble).contiguous();
  OutputFeatures out;
  out.Reset(static_cast<int>(t.size(0)), static_cast<int>(t.size(1)), kOutputFeatureDim, fps);
  std::copy(t.data_ptr<double>(), t.data_ptr<double>() + t.numel(), out.values.begin());
  return out;
}

// `m` at `fps` (<= 0: as it is), with exactly `frames` frames when that is >= 0.
Result<Motion> AtFps(const Motion& m, double fps, int frames = -1) {
  const bool same_fps = fps <= 0 || std::abs(fps - m.fps) < 1e-9;
  if (same_fps && (frames < 0 || frames == m.num_frames)) return m;
  return ResampleMotion(m, same_fps ? m.fps : fps, frames);
}
}  // namespace

Result<Motion> MotionCodec::ToMotion(const torch::Tensor& output, const PreparedRig& target,
                                     double fps, const RootStart& start, int frames) const {
  const OutputFeatures out = ToOutputFeatures(output, model_->config().data.fps);
  auto canonical = OutputToMotion(target.canonical.skeleton, out, start);
  if (!canonical.ok()) return canonical.status().WithPrefix(target.name);
  canonical->fps = model_->config().data.fps;
  const Motion source = FromCanonical(target.canonical, *canonical, target.ground_level);
  return AtFps(source, fps, frames);
}

Result<Motion> MotionCodec::Reconstruct(const PreparedClip& clip) const {
  const torch::Tensor out = ReconstructFeatures(clip, clip.target);
  auto motion = DecodeClip(clip.features, ToOutputFeatures(out, model_->config().data.fps));
  if (!motion.ok()) return motion.status().WithPrefix(clip.target.name);
  return AtFps(*motion, clip.source_fps, clip.source_motion.num_frames);
}

RootStart RetargetStart(const PreparedClip& clip, const PreparedRig& target) {
  const CanonicalRig& from = clip.target.canonical;
  const CanonicalRig& to = target.canonical;
  // The two files' worlds, aligned by their up axes (the shortest arc when they differ, as
  // between a Y-up and a Z-up export of one scene).
  const Eigen::Matrix3d worlds =
      Eigen::Quaterniond::FromTwoVectors(from.up, to.up).toRotationMatrix();
  // Source canonical -> target canonical: a turn about +Y by the angle between the two rigs'
  // reference facings, measured in the shared world.
  const Eigen::Matrix3d turn =
      to.source_to_canonical * worlds * from.source_to_canonical.transpose();
  const Eigen::Vector3d z = turn.col(2);
  const double angle = std::atan2(z.x(), z.z());
  RootStart start = MotionRootStart(clip.features.canonical, 0);
  start.heading += angle;
  const double c = std::cos(angle), s = std::sin(angle);
  const Eigen::Vector2d xz = start.ground_xz;
  start.ground_xz = Eigen::Vector2d(c * xz.x() + s * xz.y(), -s * xz.x() + c * xz.y());
  return start;
}

Result<Motion> MotionCodec::Retarget(const PreparedClip& clip, const PreparedRig& target) const {
  const torch::Tensor out = ReconstructFeatures(clip, target);
  return ToMotion(out, target, clip.source_fps, RetargetStart(clip, target),
                  clip.source_motion.num_frames);
}

Result<Motion> MotionCodec::Detokenize(const torch::Tensor& tokens, const PreparedRig& target,
                                       double fps, int model_frames, int frames) const {
  auto out = DecodeTokens(tokens, target);
  if (!out.ok()) return out.status();
  torch::Tensor o = *out;
  if (model_frames > 0 && model_frames < o.size(0)) o = o.narrow(0, 0, model_frames);
  return ToMotion(o, target, fps, {}, frames);
}

}  // namespace anyrig::pipeline
