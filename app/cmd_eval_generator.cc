// `anyrig eval generator`: kinematic probes of generated motion on a human, a fox and the
// never-trained wolf (mean and spread over seeds, each with the check a user would make), and
// the speed of text -> BVH per stage for 4 s and 10 s clips.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "app/cli_args.h"
#include "app/eval_generator.h"
#include "skeleton/bvh.h"
#include "skeleton/file_io.h"
#include "text/sentence_encoder.h"
#include "train/generator_probes.h"
#include "train/motion_codec.h"
#include "train/motion_generator.h"

namespace anyrig::app {
namespace {

constexpr int kExitInput = 1, kExitUsage = 2;
using Clock = std::chrono::steady_clock;

std::string F(double v, int digits = 2) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << v;
  return o.str();
}

struct Stat {
  std::vector<double> v;
  double mean() const {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0 : s / v.size();
  }
  double sd() const {
    const double m = mean();
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return v.size() > 1 ? std::sqrt(s / (v.size() - 1)) : 0;
  }
  std::string str(int digits = 2) const { return F(mean(), digits) + " ± " + F(sd(), digits); }
};

struct Probes {
  Stat speed, lift, left, right, joints;
};

}  // namespace

int RunEvalGenerator(const std::vector<std::string>& args) {
  const char who[] = "anyrig eval generator";
  const std::vector<OptionSpec> specs = {
      {"--model", "", "MODEL", "generator (default " + generator::DefaultGeneratorPath() + ")"},
      {"--tokenizer", "", "MODEL", "its tokenizer (default " + train::DefaultTokenizerPath() + ")"},
      {"--seeds", "", "N", "samples per prompt (default 8)"},
      {"--seconds", "", "S", "length of each probe clip (default 4)"},
      {"--threads", "", "T", "LibTorch threads (default 2)"},
      {"--wolf", "", "R.bvh", "the zero-shot quadruped (default the shared data's Wolf__Walk.bvh)"},
      {"--out-dir", "", "DIR", "write the seed-0 clip of every prompt there (for pictures)"},
      {"-o", "-o", "FILE.md", "also write the tables to this file"},
  };
  auto p = ParseArgs(args, 2, specs);
  if (!p.ok()) {
    std::cerr << who << ": " << p.status().message() << "\n";
    return kExitUsage;
  }
  if (p->help) {
    std::cout << "usage: anyrig eval generator [options]\n\noptions:\n";
    PrintOptions(std::cout, specs);
    return 0;
  }
  int seeds = 8, threads = 2;
  double seconds = 4;
  try {
    seeds = std::stoi(p->Get("--seeds", "8"));
    threads = std::stoi(p->Get("--threads", "2"));
    seconds = std::stod(p->Get("--seconds", "4"));
  } catch (const std::exception&) {
    seeds = 0;
  }
  if (seeds < 1 || threads < 1 || !(seconds > 0 && seconds <= 60)) {
    std::cerr << who << ": --seeds and --threads need positive integers, --seconds (0, 60]\n";
    return kExitUsage;
  }
  text::SetTorchThreads(threads);
  const auto load_start = Clock::now();
  auto encoder = text::SentenceEncoder::Load(text::DefaultWeightsPath());
  if (!encoder.ok()) {
    std::cerr << who << ": sentence encoder: " << encoder.status().message() << "\n";
    return kExitInput;
  }
  auto codec = train::MotionCodec::Load(p->Get("--tokenizer", train::DefaultTokenizerPath()),
                                        encoder->get());
  if (!codec.ok()) {
    std::cerr << who << ": " << codec.status().message() << "\n";
    return kExitInput;
  }
  auto gen = train::MotionGenerator::Load(p->Get("--model", generator::DefaultGeneratorPath()),
                                          codec->get(), encoder->get());
  if (!gen.ok()) {
    std::cerr << who << ": " << gen.status().message() << "\n";
    return kExitInput;
  }
  const double load_seconds = std::chrono::duration<double>(Clock::now() - load_start).count();
  const std::string source = ANYRIG_SOURCE_DIR;
  const std::string shared_data =
      std::filesystem::path(train::DefaultManifest()).parent_path().string();
  struct RigFile {
    std::string key, path;
  };
  const std::vector<RigFile> rig_files = {
      {"human", source + "/examples/rigs/human_bandai_walk.bvh"},
      {"fox", source + "/examples/rigs/fox_walk.bvh"},
      {"wolf", p->Get("--wolf", shared_data + "/quaternius/Wolf__Walk.bvh")},
  };
  std::map<std::string, train::PreparedRig> rigs;
  std::map<std::string, Motion> real;
  for (const RigFile& r : rig_files) {
    auto bvh = ReadBvhFile(r.path);
    if (!bvh.ok()) {
      std::cerr << who << ": " << bvh.status().message() << "\n";
      return kExitInput;
    }
    auto rig = (*codec)->PrepareRig(bvh->skeleton, bvh->motion, r.path);
    if (!rig.ok()) {
      std::cerr << who << ": " << rig.status().message() << "\n";
      return kExitInput;
    }
    rigs[r.key] = std::move(rig).value();
    real[r.key] = bvh->motion;
  }
  const std::string out_dir = p->Get("--out-dir");
  if (!out_dir.empty()) std::filesystem::create_directories(out_dir);
  struct Prompt {
    std::string rig, text, file;
  };
  const std::vector<Prompt> prompts = {
      {"human", "a person walks forward", "human_walks"},
      {"human", "a person runs forward", "human_runs"},
      {"human", "a person stands still", "human_stands"},
      {"human", "a person jumps up", "human_jumps"},
      {"human", "a person raises the right hand", "human_raises_right_hand"},
      {"human", "a person strolls", "human_strolls"},
      {"fox", "a fox gallops", "fox_gallops"},
      {"fox", "a fox stands idle", "fox_idle"},
      {"wolf", "a wolf gallops", "wolf_gallops"},
      {"wolf", "a wolf stands idle", "wolf_idle"},
  };
  std::map<std::string, Probes> probes;
  for (const Prompt& pr : prompts) {
    Probes& out = probes[pr.file];
    for (int s = 0; s < seeds; ++s) {
      train::GenerateRequest req;
      req.text = pr.text;
      req.seconds = seconds;
      req.seed = static_cast<uint64_t>(s);
      req.fps = 30;
      auto g = (*gen)->Generate(req, rigs[pr.rig]);
      if (!g.ok()) {
        std::cerr << who << ": " << pr.text << ": " << g.status().message() << "\n";
        return kExitInput;
      }
      auto m = train::MeasureMotion(rigs[pr.rig], g->motion);
      if (!m.ok()) {
        std::cerr << who << ": " << m.status().message() << "\n";
        return kExitInput;
      }
      out.speed.v.push_back(m->root_speed);
      out.lift.v.push_back(m->root_lift);
      out.left.v.push_back(m->left_hand_lift);
      out.right.v.push_back(m->right_hand_lift);
      out.joints.v.push_back(m->joint_speed);
      if (s == 0 && !out_dir.empty()) {
        Status w = WriteBvhFile(out_dir + "/" + pr.file + ".bvh", rigs[pr.rig].source, g->motion);
        if (!w.ok()) {
          std::cerr << who << ": " << w.message() << "\n";
          return kExitInput;
        }
      }
    }
    std::cerr << "probe \"" << pr.text << "\" on " << pr.rig << " done\n";
  }
  auto real_probe = [&](const std::string& key) {
    auto m = train::MeasureMotion(rigs[key], real[key]);
    return m.ok() ? *m : train::MotionProbe{};
  };
  const train::MotionProbe real_walk = real_probe("human");
  auto check = [](bool ok) { return ok ? "yes" : "**no**"; };
  const Probes& walk = probes["human_walks"];
  std::ostringstream md;
  md << "Kinematic probes, " << seeds << " samples per prompt (seeds 0.." << seeds - 1 << "), "
     << F(seconds, 0) << " s each, mean ± sd. Speeds in rig heights per second (the Bandai rig "
     << "is " << F(rigs["human"].canonical.height, 1) << " cm tall), lifts in rig heights.\n\n";
  md << "| prompt | rig | measure | value | check | passes |\n|---|---|---|---|---|---|\n";
  md << "| (the real walk clip examples/rigs/human_bandai_walk.bvh) | human | root speed | "
     << F(real_walk.root_speed) << " | reference | |\n";
  md << "| a person walks forward | human | root speed | " << walk.speed.str()
     << " | in [0.3, 1.2] (walking) | " << check(walk.speed.mean() >= 0.3 && walk.speed.mean() <= 1.2)
     << " |\n";
  const Probes& run = probes["human_runs"];
  md << "| a person runs forward | human | root speed | " << run.speed.str() << " | > walks ("
     << F(walk.speed.mean()) << ") | " << check(run.speed.mean() > walk.speed.mean()) << " |\n";
  const Probes& stand = probes["human_stands"];
  md << "| a person stands still | human | root speed | " << stand.speed.str()
     << " | < 0.15 | " << check(stand.speed.mean() < 0.15) << " |\n";
  const Probes& jump = probes["human_jumps"];
  md << "| a person jumps up | human | root lift | " << jump.lift.str(3) << " | > walks ("
     << F(walk.lift.mean(), 3) << ") | " << check(jump.lift.mean() > walk.lift.mean()) << " |\n";
  const Probes& hand = probes["human_raises_right_hand"];
  md << "| a person raises the right hand | human | right / left hand lift | " << hand.right.str(3)
     << " / " << hand.left.str(3) << " | right > left | "
     << check(hand.right.mean() > hand.left.mean()) << " |\n";
  const Probes& stroll = probes["human_strolls"];
  md << "| a person strolls (not a training caption) | human | root speed | " << stroll.speed.str()
     << " | > stands still (" << F(stand.speed.mean()) << ") | "
     << check(stroll.speed.mean() > stand.speed.mean()) << " |\n";
  for (const char* animal : {"fox", "wolf"}) {
    const Probes& gallop = probes[std::string(animal) + "_gallops"];
    const Probes& idle = probes[std::string(animal) + "_idle"];
    const std::string rig = std::string(animal) + (std::string(animal) == "wolf" ? " (zero-shot)" : "");
    md << "| a " << animal << " gallops | " << rig << " | joint speed (rad/s) | "
       << gallop.joints.str() << " | > stands idle (" << F(idle.joints.mean()) << ") | "
       << check(gallop.joints.mean() > idle.joints.mean()) << " |\n";
    md << "| a " << animal << " gallops | " << rig << " | root speed | " << gallop.speed.str()
       << " | > stands idle (" << F(idle.speed.mean()) << ") | "
       << check(gallop.speed.mean() > idle.speed.mean()) << " |\n";
  }
  // Speed: text -> BVH text, per stage, median of 5 runs.
  md << "\nSpeed on " << threads << " threads, text to BVH on the human rig (median of 5 runs; "
     << "loading the three models once takes " << F(load_seconds) << " s):\n\n"
     << "| clip | embed (s) | sample (s) | decode (s) | write BVH (s) | total (s) | seconds of "
        "motion per second |\n|---|---|---|---|---|---|---|\n";
  for (double clip : {4.0, 10.0}) {
    std::vector<double> e, s, d, w, t;
    for (int k = 0; k < 5; ++k) {
      const auto t0 = Clock::now();
      train::GenerateRequest req;
      req.text = "a person walks forward and waves, take " + std::to_string(k) + " of " +
                 F(clip, 0) + " s";  // a new text each time: really embedded
      req.seconds = clip;
      req.seed = static_cast<uint64_t>(k);
      req.fps = 30;
      auto g = (*gen)->Generate(req, rigs["human"]);
      if (!g.ok()) {
        std::cerr << who << ": " << g.status().message() << "\n";
        return kExitInput;
      }
      const auto t1 = Clock::now();
      const std::string bvh = WriteBvhString(rigs["human"].source, g->motion);
      const double write = std::chrono::duration<double>(Clock::now() - t1).count();
      e.push_back(g->embed_seconds);
      s.push_back(g->sample_seconds);
      d.push_back(g->decode_seconds);
      w.push_back(write + (bvh.empty() ? 1 : 0));
      t.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
    }
    auto med = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    md << "| " << F(clip, 0) << " s | " << F(med(e), 3) << " | " << F(med(s), 3) << " | "
       << F(med(d), 3) << " | " << F(med(w), 3) << " | " << F(med(t), 3) << " | "
       << F(clip / med(t), 1) << " |\n";
  }
  std::cout << md.str();
  if (p->Has("-o")) {
    Status s = WriteFileAtomically(p->Get("-o"), md.str());
    if (!s.ok()) {
      std::cerr << who << ": " << s.message() << "\n";
      return kExitInput;
    }
  }
  return 0;
}

}  // namespace anyrig::app
