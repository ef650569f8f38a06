// `anyrig eval rigs LIST.tsv`: how the models do on rigs a user brings, each file beside plain
// baselines. Per file: reconstruction against holding the clip's mean pose (world positions,
// heading and path kept), retargeting onto a copy with other proportions against copying the
// rotations (the ground truth there), and a generated walk's arm hang and ground contact
// beside the file's own clip. LIST: one file a line, tab-separated
//   file  kind(human|creature)  prompt  left_hand,right_hand  left_shoulder,right_shoulder
// (paths relative to the list; '-' where a rig has no hands). A file that fails is a row that
// says why; the rest still run.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "app/cli_args.h"
#include "app/eval_generator.h"
#include "pipeline/motion_codec.h"
#include "pipeline/models.h"
#include "pipeline/motion_generator.h"
#include "skeleton/bvh.h"
#include "skeleton/file_io.h"
#include "skeleton/kinematics.h"
#include "text/sentence_encoder.h"
#include "train/evaluation.h"

namespace anyrig::app {
namespace {

constexpr int kExitInput = 1, kExitUsage = 2;

std::string F(double v, int digits = 2) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << v;
  return o.str();
}

struct Entry {
  std::string file, kind, prompt;
  std::string hands[2], shoulders[2];
  int line = 0;
};

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string part;
  std::istringstream in(s);
  while (std::getline(in, part, sep)) out.push_back(part);
  return out;
}

Result<std::vector<Entry>> ReadList(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open");
  std::vector<Entry> out;
  std::string line;
  const std::string dir = std::filesystem::path(path).parent_path().string();
  for (int n = 1; std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const auto f = Split(line, '\t');
    if (f.size() != 5) {
      return Status::Error(path + ":" + std::to_string(n) + ": expected 5 tab-separated fields "
                           "(file, kind, prompt, hands, shoulders), found " + std::to_string(f.size()));
    }
    Entry e;
    e.file = f[0].empty() || f[0][0] == '/' ? f[0] : dir + "/" + f[0];
    e.kind = f[1];
    e.prompt = f[2];
    e.line = n;
    if (e.kind != "human" && e.kind != "creature") {
      return Status::Error(path + ":" + std::to_string(n) + ": kind must be human or creature, got '" +
                           e.kind + "'");
    }
    const auto hands = Split(f[3], ','), shoulders = Split(f[4], ',');
    if (hands.size() == 2 && shoulders.size() == 2) {
      for (int k = 0; k < 2; ++k) e.hands[k] = hands[k], e.shoulders[k] = shoulders[k];
    }
    out.push_back(e);
  }
  return out;
}

// Heights (source units along the rig's up) of joints in every frame.
std::vector<std::vector<double>> Heights(const Skeleton& s, const Motion& m, const Eigen::Vector3d& up,
                                         const std::vector<int>& joints) {
  const WorldMotion w = ForwardKinematics(s, m);
  std::vector<std::vector<double>> out(joints.size(), std::vector<double>(w.num_frames));
  for (size_t k = 0; k < joints.size(); ++k) {
    for (int t = 0; t < w.num_frames; ++t) out[k][t] = up.dot(w.position(t, joints[k]));
  }
  return out;
}

// Mean over frames and both sides of (shoulder - hand) height, in rig heights; NaN without
// hands.
double ArmHang(const Entry& e, const pipeline::PreparedRig& rig, const Motion& m) {
  std::vector<int> joints;
  for (int k = 0; k < 2; ++k) {
    const int h = rig.source.Find(e.hands[k]), s = rig.source.Find(e.shoulders[k]);
    if (h < 0 || s < 0) return NAN;
    joints.push_back(h);
    joints.push_back(s);
  }
  const auto y = Heights(rig.source, m, rig.canonical.up, joints);
  double sum = 0;
  int count = 0;
  for (int k = 0; k < 2; ++k) {
    for (size_t t = 0; t < y[0].size(); ++t, ++count) sum += y[2 * k + 1][t] - y[2 * k][t];
  }
  return count > 0 ? sum / count / rig.canonical.height : NAN;
}

// Largest distance of the lowest joint or End Site from the rig's ground over the frames, in
// rig heights: a body that floats or sinks shows here.
double GroundGap(const pipeline::PreparedRig& rig, const Motion& m) {
  const WorldMotion w = ForwardKinematics(rig.source, m);
  double worst = 0;
  for (int t = 0; t < w.num_frames; ++t) {
    double low = 1e300;
    for (int j = rig.canonical.motion_root; j < w.num_joints; ++j) {
      low = std::min(low, rig.canonical.up.dot(w.position(t, j)));
    }
    for (int s = 0; s < w.num_end_sites; ++s) low = std::min(low, rig.canonical.up.dot(w.end_site(t, s)));
    worst = std::max(worst, std::abs(low - rig.ground_level));
  }
  return worst / rig.canonical.height;
}

}  // namespace

int RunEvalRigs(const std::vector<std::string>& args) {
  const char usage[] =
      "usage: anyrig eval rigs LIST.tsv [-o REPORT.md] [--tokenizer M] [--generator M] [--threads T]\n"
      "  each file of LIST beside its baselines: reconstruction vs the clip's mean pose (%h),\n"
      "  retargeting onto other proportions (arms x1.25, legs x0.85, rest x1.1; SAME x1e-3) vs\n"
      "  copying the rotations, a generated walk's arm hang and ground gap (rig heights) vs the\n"
      "  file's own clip\n";
  const std::vector<OptionSpec> specs = {
      {"-o", "-o", "FILE", "also write the table (Markdown) to FILE"},
      {"--tokenizer", "", "MODEL", "tokenizer (default " + pipeline::DefaultTokenizerPath() + ")"},
      {"--generator", "", "MODEL", "generator (default " + generator::DefaultGeneratorPath() + ")"},
      {"--seconds", "", "S", "length of the generated walk (default 4)"},
      {"--bvh-dir", "", "DIR", "also write each file's reconstruction and generated walk there"},
      {"--threads", "", "T", "LibTorch threads (default 2)"},
  };
  auto p = ParseArgs(args, 2, specs);
  if (!p.ok() || p->help || p->positional.size() != 1) {
    (p.ok() && p->help ? std::cout : std::cerr) << usage << "\noptions:\n";
    PrintOptions(p.ok() && p->help ? std::cout : std::cerr, specs);
    return p.ok() && p->help ? 0 : kExitUsage;
  }
  int threads = 2;
  double seconds = 4;
  if ((p->Has("--threads") && !ParseInteger(p->Get("--threads"), 1, 256, &threads)) ||
      (p->Has("--seconds") && (!ParseNumber(p->Get("--seconds"), &seconds) || !(seconds > 0 && seconds <= 60)))) {
    std::cerr << "anyrig eval rigs: --threads needs an integer in [1, 256], --seconds a number in (0, 60]\n";
    return kExitUsage;
  }
  auto list = ReadList(p->positional[0]);
  if (!list.ok()) {
    std::cerr << "anyrig eval rigs: " << list.status().message() << "\n";
    return kExitInput;
  }
  text::SetTorchThreads(threads);
  auto models = pipeline::LoadModels(p->Get("--tokenizer"), p->Get("--generator"));
  if (!models.ok()) {
    std::cerr << "anyrig eval rigs: " << models.status().message() << "\n";
    return kExitInput;
  }
  pipeline::MotionCodec* codec = models->codec.get();
  pipeline::MotionGenerator* gen = models->generator.get();
  if (gen == nullptr) std::cerr << "anyrig eval rigs: no generated walks: " << models->generator_status.message() << "\n";

  std::ostringstream table;
  table << "| file | kind | joints | frames | fps | reference, up | recon %h | mean pose %h | ratio | "
           "recon world %h | retarget | copy rotations | walk arm hang (clip) | walk ground gap (clip) |\n"
        << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  struct Sum {
    double ratio = 0, retarget = 0, hang = 0, gap = 0;
    int n = 0, hangs = 0, gaps = 0;
  } sums[2];
  for (const Entry& e : *list) {
    const std::string name = std::filesystem::path(e.file).filename().string();
    std::cerr << "eval rigs: " << name << "\n";
    auto clip = codec->PrepareClip(e.file);
    if (!clip.ok()) {
      table << "| " << name << " | " << e.kind << " | error: " << clip.status().message() << " ||||||||||||\n";
      continue;
    }
    const pipeline::PreparedRig& rig = clip->target;
    const Skeleton& s = rig.source;
    const Motion& truth = clip->source_motion;
    const double h = rig.canonical.height;
    auto recon = codec->Reconstruct(*clip);
    // Pose error (root-relative, heading kept) against the mean pose; the world error with the
    // integrated path beside it.
    const double recon_error = recon.ok() ? 100 * train::MeanWorldError(s, truth, *recon, h, true) : NAN;
    const double recon_world = recon.ok() ? 100 * train::MeanWorldError(s, truth, *recon, h) : NAN;
    const std::string stem = std::filesystem::path(e.file).stem().string();
    const std::string bvh_dir = p->Get("--bvh-dir", "");
    if (!bvh_dir.empty() && recon.ok()) WriteBvhFile(bvh_dir + "/" + stem + ".reconstructed.bvh", s, *recon);
    const double mean_error = 100 * train::MeanWorldError(s, truth, train::MeanPoseMotion(s, truth), h, true);
    const train::RigVariant variant = train::MakeProportionVariant(s, truth, 1.25, 0.85, 1.1);
    double retarget = NAN;
    auto target = codec->PrepareRig(variant.skeleton, variant.motion, name + " variant");
    if (target.ok()) {
      auto moved = codec->Retarget(*clip, *target);
      if (moved.ok()) retarget = train::RetargetError(variant.skeleton, variant.motion, *moved, target->canonical.height);
    }
    const double copied = train::RetargetError(variant.skeleton, variant.motion, variant.motion, h);
    double hang = NAN, gap = NAN;
    const double clip_hang = ArmHang(e, rig, truth), clip_gap = GroundGap(rig, truth);
    if (gen != nullptr) {
      pipeline::GenerateRequest request;
      request.text = e.prompt;
      request.seconds = seconds;
      request.seed = 1;
      request.fps = truth.fps;
      auto out = gen->Generate(request, rig);
      if (out.ok()) {
        if (!bvh_dir.empty()) WriteBvhFile(bvh_dir + "/" + stem + ".walk.bvh", s, out->motion);
        hang = ArmHang(e, rig, out->motion);
        gap = GroundGap(rig, out->motion);
      }
    }
    const int k = e.kind == "human" ? 0 : 1;
    if (std::isfinite(recon_error) && mean_error > 0) {
      sums[k].ratio += recon_error / mean_error;
      ++sums[k].n;
      if (std::isfinite(retarget)) sums[k].retarget += retarget;
    }
    if (std::isfinite(hang)) sums[k].hang += hang, ++sums[k].hangs;
    if (std::isfinite(gap)) sums[k].gap += gap, ++sums[k].gaps;
    table << "| " << name << " | " << e.kind << " | " << s.num_joints() << " | " << truth.num_frames
          << " | " << F(truth.fps, 0) << " | " << rig.canonical.reference_source.substr(0, rig.canonical.reference_source.find(','))
          << ", " << rig.canonical.up_source << " | " << F(recon_error, 1)
          << " | " << F(mean_error, 1) << " | " << F(recon_error / mean_error) << " | " << F(recon_world, 1)
          << " | " << F(retarget)
          << " | " << F(copied) << " | " << F(hang) << " (" << F(clip_hang) << ") | " << F(gap) << " ("
          << F(clip_gap) << ") |\n";
  }
  table << "\n| kind | files | mean ratio to the mean pose | mean retarget | mean arm hang | mean ground gap |\n"
        << "|---|---|---|---|---|---|\n";
  for (int k = 0; k < 2; ++k) {
    const Sum& m = sums[k];
    table << "| " << (k == 0 ? "human" : "creature") << " | " << m.n << " | "
          << F(m.n ? m.ratio / m.n : NAN) << " | " << F(m.n ? m.retarget / m.n : NAN) << " | "
          << F(m.hangs ? m.hang / m.hangs : NAN) << " | " << F(m.gaps ? m.gap / m.gaps : NAN) << " |\n";
  }
  std::cout << table.str();
  if (p->Has("-o")) {
    Status s = WriteFileAtomically(p->Get("-o"), table.str());
    if (!s.ok()) {
      std::cerr << "anyrig eval rigs: " << s.message() << "\n";
      return kExitInput;
    }
  }
  return 0;
}

}  // namespace anyrig::app
