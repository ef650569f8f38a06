#include "train/fine_tune.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <sstream>

#include "pipeline/motion_codec.h"
#include "train/evaluation.h"

namespace anyrig::train {
namespace {

bool Starts(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

std::string JoinParts(const std::vector<std::string>& parts) {
  std::string out;
  for (const std::string& p : parts) out += (out.empty() ? "" : ", ") + p;
  return out;
}

}  // namespace

std::string TokenizerPart(const std::string& k) {
  if (Starts(k, "encoder_modulation") || Starts(k, "decoder_modulation")) return "modulation";
  if (Starts(k, "encoder") || Starts(k, "to_latent") || Starts(k, "down") || Starts(k, "vae_head")) {
    return "encoder";
  }
  if (Starts(k, "quantizer")) return "codebooks";
  return "decoder";  // up, decoder_input, decoder_blocks, head
}

std::string GeneratorPart(const std::string& k) {
  if (Starts(k, "masked") || Starts(k, "token_embedding")) return "masked_transformer";
  if (Starts(k, "residual") || Starts(k, "layer_")) return "residual_transformer";
  if (Starts(k, "rig_")) return "rig_encoder";
  if (Starts(k, "text_proj") || k == "null_text") return "text_projection";
  if (Starts(k, "length_head")) return "length_estimator";
  return "other";
}

const std::vector<std::string>& TokenizerParts() {
  static const std::vector<std::string> parts = {"encoder", "modulation", "codebooks", "decoder"};
  return parts;
}

const std::vector<std::string>& GeneratorParts() {
  static const std::vector<std::string> parts = {"masked_transformer", "residual_transformer",
                                                 "rig_encoder", "text_projection",
                                                 "length_estimator"};
  return parts;
}

Result<torch::OrderedDict<std::string, torch::Tensor>> TrainableParameters(
    const torch::OrderedDict<std::string, torch::Tensor>& parameters,
    const std::vector<std::string>& freeze, bool generator) {
  const std::vector<std::string>& known = generator ? GeneratorParts() : TokenizerParts();
  for (const std::string& f : freeze) {
    if (std::find(known.begin(), known.end(), f) == known.end()) {
      return Status::Error("--freeze: unknown part '" + f + "' (parts: " + JoinParts(known) + ")");
    }
  }
  torch::OrderedDict<std::string, torch::Tensor> out;
  for (const auto& p : parameters) {
    const std::string part = generator ? GeneratorPart(p.key()) : TokenizerPart(p.key());
    const bool frozen = std::find(freeze.begin(), freeze.end(), part) != freeze.end();
    torch::Tensor t = p.value();
    t.set_requires_grad(!frozen);
    if (!frozen) out.insert(p.key(), t);
  }
  if (out.is_empty()) {
    return Status::Error("--freeze " + JoinParts(freeze) + " leaves no parameter to train");
  }
  return out;
}

int HoldOutClips(Corpus* corpus, int every) {
  if (every <= 0) return 0;
  std::map<int, std::vector<int>> by_rig;
  for (size_t i = 0; i < corpus->clips.size(); ++i) {
    if (corpus->clips[i].split == "train") by_rig[corpus->clips[i].rig].push_back(static_cast<int>(i));
  }
  int held = 0;
  for (auto& [rig, clips] : by_rig) {
    std::sort(clips.begin(), clips.end(), [&](int a, int b) {
      return corpus->clips[a].file < corpus->clips[b].file;
    });
    int here = 0;
    for (size_t k = 0; k < clips.size(); ++k) {
      if (static_cast<int>(k % every) == every - 1) {
        corpus->clips[clips[k]].split = "heldout";
        ++here;
      }
    }
    if (here == 0 && clips.size() >= 2) {
      corpus->clips[clips.back()].split = "heldout";
      ++here;
    }
    held += here;
  }
  return held;
}

std::vector<std::string> StatisticsWarnings(const Corpus& corpus, const std::vector<int>& clips,
                                            const FeatureStats& stats, double limit) {
  std::map<int, std::vector<int>> by_rig;
  for (int c : clips) by_rig[corpus.clips[c].rig].push_back(c);
  std::vector<std::string> out;
  for (const auto& [rig, list] : by_rig) {
    std::vector<torch::Tensor> parts;
    for (int c : list) parts.push_back(corpus.clips[c].features.reshape({-1, kDynamicFeatureDim}));
    const torch::Tensor mean = torch::cat(parts).mean(0);
    double worst = 0;
    int channel = 0;
    for (int d = 0; d < kDynamicFeatureDim; ++d) {
      const double z = std::abs(mean[d].item<double>() - stats.dynamic_mean[d]) /
                       std::max(stats.dynamic_std[d], 1e-6);
      if (z > worst) {
        worst = z;
        channel = d;
      }
    }
    if (worst > limit) {
      std::ostringstream w;
      w << std::setprecision(3) << "rig " << corpus.rigs[rig].name << " ("
        << corpus.clips[list[0]].file << "): its motion features lie far outside the "
        << "pre-trained statistics (feature channel " << channel << " is " << worst
        << " standard deviations from the pre-trained mean); the model keeps its normalisation, "
        << "so expect slow tuning or poor reconstruction";
      out.push_back(w.str());
    }
  }
  return out;
}

Result<HeldOutScore> ScoreTokenizer(const std::string& model_path,
                                    const std::vector<std::string>& bvh_paths,
                                    text::SentenceEncoder* encoder,
                                    const std::string& profiles_dir) {
  auto codec = pipeline::MotionCodec::Load(model_path, encoder, profiles_dir);
  if (!codec.ok()) return codec.status();
  HeldOutScore score;
  for (const std::string& path : bvh_paths) {
    auto clip = (*codec)->PrepareClip(path);
    if (!clip.ok()) return clip.status();
    const ClipMetrics m = EvaluateReconstruction(**codec, *clip);
    score.jr += m.jr;
    score.jp += m.jp;
    score.jp_local += m.jp_local;
    ++score.clips;
  }
  if (score.clips > 0) {
    score.jr /= score.clips;
    score.jp /= score.clips;
    score.jp_local /= score.clips;
  }
  return score;
}

}  // namespace anyrig::train
