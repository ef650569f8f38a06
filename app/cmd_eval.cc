// `anyrig eval tokenizer`: reconstruction metrics on a manifest split, the rest-pose
// baseline beside them, and the retargeting error on rig variants with known ground truth.
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "app/cli_args.h"
#include "app/command.h"
#include "app/eval_generator.h"
#include "pipeline/motion_codec.h"
#include "skeleton/file_io.h"
#include "skeleton/manifest.h"
#include "text/sentence_encoder.h"
#include "train/corpus.h"
#include "train/evaluation.h"

namespace {

using anyrig::app::OptionSpec;
using anyrig::train::ClipMetrics;

constexpr int kExitInput = 1, kExitUsage = 2;

struct Mean {
  double jr = 0, rt = 0, jp = 0, jpl = 0, fs = 0, gp = 0, jp_cm = 0, rt_cm = 0, jpl_cm = 0;
  int n = 0, n_cm = 0;
  void Add(const ClipMetrics& m) {
    jr += m.jr, rt += m.rt, jp += m.jp, jpl += m.jp_local, fs += m.fs, gp += m.gp, ++n;
    if (m.jp_cm >= 0) jp_cm += m.jp_cm, rt_cm += m.rt_cm, jpl_cm += m.jp_local_cm, ++n_cm;
  }
};

std::string F(double v, int digits = 3) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << v;
  return o.str();
}

std::string Row(const std::string& name, const Mean& m) {
  std::ostringstream o;
  const double n = std::max(1, m.n);
  o << "| " << name << " | " << m.n << " | " << F(m.jr / n, 4) << " | " << F(m.rt / n, 2) << " | "
    << F(m.jp / n, 2) << " | " << (m.n_cm ? F(m.jp_cm / m.n_cm, 2) : "-") << " | "
    << F(m.jpl / n, 2) << " | " << (m.n_cm ? F(m.jpl_cm / m.n_cm, 2) : "-") << " | "
    << F(m.fs / n, 2) << " | " << F(m.gp / n, 2) << " |";
  return o.str();
}

const std::vector<OptionSpec>& Options() {
  static const std::vector<OptionSpec> specs = {
      {"--split", "", "S", "manifest split: test, zeroshot or cross (default test)"},
      {"--manifest", "", "FILE", "manifest (default " + anyrig::train::DefaultManifest() + ")"},
      {"--model", "", "MODEL", "tokenizer model (default " + anyrig::pipeline::DefaultTokenizerPath() + ")"},
      {"--max-clips", "", "N", "evaluate at most N clips, evenly spread over the split (default all)"},
      {"--retarget", "", "", "also the retargeting error on bone-length and inserted/renamed variants"},
      {"--source", "", "S", "only clips of this manifest source (e.g. bandai-ds1)"},
      {"--threads", "", "T", "LibTorch threads (default 2)"},
      {"-o", "-o", "FILE", "also write the tables (Markdown) to FILE"},
  };
  return specs;
}

int RunEval(const std::vector<std::string>& args) {
  const char usage[] =
      "usage: anyrig eval tokenizer [--split test|zeroshot|cross] [options]\n"
      "       anyrig eval generator [options] (kinematic probes and speed; see --help)\n"
      "       anyrig eval rigs LIST.tsv [options] (your own rigs beside baselines; see --help)\n"
      "       anyrig eval prompts PROMPTS.tsv --human A.bvh --creature B.bvh (plain language)\n"
      "  JR (rad), RT, JP (world path), JPL (facing frame), FS, GP (% of rig height; cm where\n"
      "  the unit is known)\n";
  if (args.size() < 2 || args[1] == "--help" || args[1] == "-h") {
    std::cout << usage << "\noptions:\n";
    anyrig::app::PrintOptions(std::cout, Options());
    return args.size() < 2 ? kExitUsage : 0;
  }
  if (args[1] == "generator") return anyrig::app::RunEvalGenerator(args);
  if (args[1] == "rigs") return anyrig::app::RunEvalRigs(args);
  if (args[1] == "prompts") return anyrig::app::RunEvalPrompts(args);
  if (args[1] != "tokenizer") {
    std::cerr << "anyrig eval: unknown model '" << args[1] << "' (tokenizer, generator, rigs or prompts)\n";
    return kExitUsage;
  }
  auto p = anyrig::app::ParseArgs(args, 2, Options());
  if (!p.ok()) {
    std::cerr << "anyrig eval tokenizer: " << p.status().message() << "\n";
    return kExitUsage;
  }
  if (p->help) {
    std::cout << usage << "\noptions:\n";
    anyrig::app::PrintOptions(std::cout, Options());
    return 0;
  }
  int threads = 2, max_clips = 1 << 30;
  const auto positive = [&](const std::string& name, int* out) {
    return !p->Has(name) || anyrig::app::ParseInteger(p->Get(name), 1, 1 << 30, out);
  };
  if (!positive("--threads", &threads) || !positive("--max-clips", &max_clips)) {
    std::cerr << "anyrig eval tokenizer: --threads and --max-clips need positive integers\n";
    return kExitUsage;
  }
  anyrig::text::SetTorchThreads(threads);
  const std::string split = p->Get("--split", "test");
  const std::string manifest = p->Get("--manifest", anyrig::train::DefaultManifest());
  auto entries = anyrig::ReadManifest(manifest);
  if (!entries.ok()) {
    std::cerr << "anyrig eval tokenizer: " << entries.status().message() << "\n";
    return kExitInput;
  }
  std::vector<anyrig::ManifestEntry> selected;
  for (const auto& e : *entries) {
    if (e.split == split && (!p->Has("--source") || e.source == p->Get("--source"))) selected.push_back(e);
  }
  if (selected.empty()) {
    std::cerr << "anyrig eval tokenizer: " << manifest << ": no clip in split '" << split << "'\n";
    return kExitInput;
  }
  if (static_cast<int>(selected.size()) > max_clips) {
    std::vector<anyrig::ManifestEntry> spread;
    for (int i = 0; i < max_clips; ++i) spread.push_back(selected[i * selected.size() / max_clips]);
    selected = spread;
  }
  auto encoder = anyrig::text::SentenceEncoder::Load(anyrig::text::DefaultWeightsPath());
  if (!encoder.ok()) {
    std::cerr << "anyrig eval tokenizer: " << encoder.status().message() << "\n";
    return kExitInput;
  }
  const std::string model_path = p->Get("--model", anyrig::pipeline::DefaultTokenizerPath());
  auto codec = anyrig::pipeline::MotionCodec::Load(model_path, encoder->get());
  if (!codec.ok()) {
    std::cerr << "anyrig eval tokenizer: " << codec.status().message() << "\n";
    return kExitInput;
  }
  std::map<std::string, Mean> model_by_group, base_by_group;
  Mean model_all, base_all;
  double internal = 0, cross = 0, internal_local = 0, cross_local = 0;
  double cross_carried = 0, cross_carried_local = 0;
  int retargeted = 0;
  size_t index = 0;
  for (const auto& e : selected) {
    ++index;
    std::cerr << "\r" << index << "/" << selected.size() << " " << e.file.substr(0, 50)
              << std::string(10, ' ') << std::flush;
    auto clip = (*codec)->PrepareClip(anyrig::ManifestClipPath(manifest, e));
    if (!clip.ok()) {
      std::cerr << "\nanyrig eval tokenizer: " << clip.status().message() << "\n";
      return kExitInput;
    }
    const std::string group = e.family == "human" ? e.source : e.species;
    const ClipMetrics m = anyrig::train::EvaluateReconstruction(**codec, *clip);
    const ClipMetrics b = anyrig::train::EvaluateRestPoseBaseline(*clip);
    model_by_group[group].Add(m);
    base_by_group[group].Add(b);
    model_all.Add(m);
    base_all.Add(b);
    if (p->Has("--retarget")) {
      // The clip's rig and motion as read (PrepareClip keeps them).
      const anyrig::Skeleton& skeleton = clip->target.source;
      const anyrig::Motion& motion = clip->source_motion;
      const anyrig::train::RigVariant variants[2] = {
          anyrig::train::MakeBoneLengthVariant(skeleton, motion, 1000 + index),
          anyrig::train::MakeInsertRenameVariant(skeleton, motion)};
      // internal, cross, and cross once more with the source's reference pose carried over
      double errors[3] = {0, 0, 0}, local[3] = {0, 0, 0};
      bool ok = true;
      for (int k = 0; k < 3 && ok; ++k) {
        const anyrig::train::RigVariant& variant = variants[k == 0 ? 0 : 1];
        anyrig::RigProfile profile = (*codec)->ProfileFor(variant.skeleton);
        if (k == 2) {
          profile.reference_pose =
              anyrig::train::CarriedReferencePose(variant, clip->target.canonical.reference);
        }
        auto rig = (*codec)->PrepareRig(variant.skeleton, variant.motion, e.file + " variant", "",
                                        profile);
        if (!rig.ok()) {
          std::cerr << "\n" << rig.status().message() << " (skipped)\n";
          ok = false;
          break;
        }
        auto result = (*codec)->Retarget(*clip, *rig);
        if (!result.ok()) {
          ok = false;
          break;
        }
        errors[k] = anyrig::train::RetargetError(variant.skeleton, variant.motion, *result,
                                                 rig->canonical.height);
        local[k] = anyrig::train::RetargetError(variant.skeleton, variant.motion, *result,
                                                rig->canonical.height, true);
      }
      if (ok) {
        internal += errors[0];
        cross += errors[1];
        cross_carried += errors[2];
        internal_local += local[0];
        cross_local += local[1];
        cross_carried_local += local[2];
        ++retargeted;
      }
    }
  }
  std::cerr << "\n";
  std::ostringstream out;
  out << "model: " << model_path << " (hash " << (*codec)->model_hash() << "), split " << split
      << ", " << model_all.n << " clips\n\n";
  const std::string header =
      "| group | clips | JR (rad) | RT (%h) | JP (%h) | JP (cm) | JPL (%h) | JPL (cm) | FS (%h/s) | GP (%h) |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n";
  out << "reconstruction (tokens of all 6 layers, windows of " << (*codec)->model().config().data.window
      << " frames blended):\n\n" << header;
  for (const auto& [g, m] : model_by_group) out << Row(g, m) << "\n";
  out << Row("**all**", model_all) << "\n\nrest-pose baseline (root on the true path, every other "
      "joint at the reference pose):\n\n" << header;
  for (const auto& [g, m] : base_by_group) out << Row(g, m) << "\n";
  out << Row("**all**", base_all) << "\n";
  if (retargeted > 0) {
    out << "\nretargeting error (SAME: mean squared global position error / height^2 x 1000), "
        << retargeted << " clips: internal (bone lengths x[0.8, 1.25]) " << F(internal / retargeted, 2)
        << ", cross (a joint inserted in every limb bone, joints renamed) " << F(cross / retargeted, 2)
        << "; relative to the root in each frame: internal " << F(internal_local / retargeted, 2)
        << ", cross " << F(cross_local / retargeted, 2) << "\n"
        << "\nThe cross variant matches no rig profile, so it gets the reference pose of a user's "
        << "unprofiled rig: its rest pose where plausible, else frame 0 (Bandai's rest pose lays the "
        << "bones along X, so frame 0); the internal one keeps the source's profile. Cross "
        << "with the source's reference pose carried over (inserted joints at rest): "
        << F(cross_carried / retargeted, 2) << ", relative to the root "
        << F(cross_carried_local / retargeted, 2) << "\n";
  }
  std::cout << out.str();
  if (p->Has("-o")) {
    const anyrig::Status s = anyrig::WriteFileAtomically(p->Get("-o"), out.str());
    if (!s.ok()) {
      std::cerr << "anyrig eval tokenizer: " << s.message() << "\n";
      return kExitInput;
    }
  }
  return 0;
}

const anyrig::app::CommandRegistration kEval{"eval", "tokenizer metrics, generator probes", RunEval};

}  // namespace
