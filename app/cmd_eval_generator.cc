// `anyrig eval generator`: kinematic probes of generated motion on a human, a fox and the
// never-trained wolf (mean and spread over seeds, each with the check a user would make), and
// the speed of text -> BVH per stage for 4 s and 10 s clips.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "app/cli_args.h"
#include "app/eval_generator.h"
#include "generator/sampling.h"
#include "pipeline/motion_codec.h"
#include "pipeline/motion_generator.h"
#include "skeleton/bvh.h"
#include "skeleton/file_io.h"
#include "text/sentence_encoder.h"
#include "train/generator_probes.h"
#include "train/generator_trainer.h"
#include "train/text_motion_evaluator.h"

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

// The metrics table: real test motion, the generator (over `repeats` seeds, 95% interval)
// and the retrieval baseline (the training clip of the nearest caption), scored by an
// evaluator trained here on the training clips.
// Paraphrases of test captions by clip file (bench/plain_language/paraphrased_test.jsonl:
// {"file", "caption", ...} a line); errors name the file and line.
Result<std::map<std::string, std::string>> ReadParaphrases(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot open");
  std::map<std::string, std::string> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object() || !j.contains("file") || !j.contains("caption") ||
        !j["file"].is_string() || !j["caption"].is_string()) {
      return Status::Error(path + ":" + std::to_string(n) + ": expected {\"file\": ..., \"caption\": ...}");
    }
    out[j["file"].get<std::string>()] = j["caption"].get<std::string>();
  }
  return out;
}

Status Metrics(const pipeline::MotionCodec& codec, const pipeline::MotionGenerator& gen,
               text::SentenceEncoder* encoder, const std::string& cache, int repeats, int steps,
               const std::string& paraphrases_path, std::ostream& md) {
  train::CorpusOptions co;
  co.manifest = train::DefaultManifest();
  co.splits = {"train", "test"};
  co.cache = cache;
  co.verbose = false;
  auto corpus = train::LoadCorpus(co, codec.model().config().data, encoder);
  if (!corpus.ok()) return corpus.status();
  train::TokenCorpusOptions token_options;
  token_options.loop_seconds = gen.model().config().train.loop_seconds;
  token_options.verbose = false;
  auto tokens = train::BuildTokenCorpus(codec, *corpus, encoder, token_options);
  if (!tokens.ok()) return tokens.status();
  train::EvaluatorOptions eo;
  eo.steps = steps;
  std::ostringstream log;
  auto evaluator = train::TextMotionEvaluator::Train(*tokens, codec, eo, log);
  std::vector<int> test, train_items;
  for (size_t i = 0; i < tokens->sequences.size(); ++i) {
    const auto& s = tokens->sequences[i];
    if (s.captions.empty()) continue;
    (s.split == "test" ? test : train_items).push_back(static_cast<int>(i));
  }
  if (test.size() < 4) return Status::Error("the test split has too few captioned clips");
  std::vector<torch::Tensor> real;
  std::vector<torch::Tensor> first_captions;
  for (int i : test) {
    real.push_back(tokens->sequences[i].tokens);
    first_captions.push_back(tokens->text[tokens->sequences[i].captions[0]]);
  }
  // One table: the test clips asked for with `captions` (one embedding row per test clip).
  const auto score = [&](const std::vector<torch::Tensor>& captions, const std::string& what) {
    std::vector<torch::Tensor> retrieved;
    std::vector<torch::Tensor> text_rows;
    for (size_t n = 0; n < test.size(); ++n) {
      text_rows.push_back(captions[n]);
      // retrieval baseline: the training clip whose caption is nearest (cosine of the sentence
      // embeddings) to this test caption
      double best = -2;
      int best_item = train_items[0];
      for (int j : train_items) {
        for (int c : tokens->sequences[j].captions) {
          const double cos = torch::dot(tokens->text[c], text_rows.back()).item<double>();
          if (cos > best) best = cos, best_item = j;
        }
      }
      retrieved.push_back(tokens->sequences[best_item].tokens);
    }
    const torch::Tensor text = torch::stack(text_rows);
    auto& net = const_cast<generator::GeneratorModel&>(gen.model()).network;
    const auto& sc = gen.model().config().sample;
    // real: the two halves of the test set against each other for FID (its noise floor)
    Stat r1, r2, r3, fid, mm, div;
    Stat g1, g2, g3, gfid, gmm, gdiv, mmod;
    for (int rep = 0; rep < repeats; ++rep) {
      train::GenerationScores real_s = train::ScoreMotions(*evaluator, real, text, real, 100 + rep);
      std::vector<torch::Tensor> half1, half2;
      for (size_t k = 0; k < real.size(); ++k) (k % 2 == 0 ? half1 : half2).push_back(real[k]);
      {
        torch::NoGradGuard no_grad;
        real_s.fid = train::FrechetDistance(evaluator->EmbedMotion(half1), evaluator->EmbedMotion(half2));
      }
      r1.v.push_back(real_s.r1), r2.v.push_back(real_s.r2), r3.v.push_back(real_s.r3);
      fid.v.push_back(real_s.fid), mm.v.push_back(real_s.mm_dist), div.v.push_back(real_s.diversity);
      std::vector<torch::Tensor> generated;
      for (size_t k = 0; k < test.size(); ++k) {
        const auto& s = tokens->sequences[test[k]];
        generator::SampleOptions o;
        o.steps = sc.steps, o.cfg = sc.cfg, o.temperature = sc.temperature, o.top_k = sc.top_k;
        o.seed = static_cast<uint64_t>(rep * 100003 + k);
        generated.push_back(generator::SampleTokens(net, text[k], tokens->rigs[s.rig],
                                                    static_cast<int>(s.tokens.size(0)), o)
                                .to(torch::kLong));
      }
      const train::GenerationScores g = train::ScoreMotions(*evaluator, generated, text, real, 200 + rep);
      g1.v.push_back(g.r1), g2.v.push_back(g.r2), g3.v.push_back(g.r3);
      gfid.v.push_back(g.fid), gmm.v.push_back(g.mm_dist), gdiv.v.push_back(g.diversity);
      // multimodality: 10 captions x 5 generations each, mean distance between pairs
      double mdist = 0;
      int pairs = 0;
      for (size_t k = 0; k < std::min<size_t>(10, test.size()); ++k) {
        const auto& s = tokens->sequences[test[k]];
        std::vector<torch::Tensor> many;
        for (int j = 0; j < 5; ++j) {
          generator::SampleOptions o;
          o.steps = sc.steps, o.cfg = sc.cfg, o.temperature = sc.temperature, o.top_k = sc.top_k;
          o.seed = static_cast<uint64_t>(rep * 1000003 + k * 10 + j + 7);
          many.push_back(generator::SampleTokens(net, text[k], tokens->rigs[s.rig],
                                                 static_cast<int>(s.tokens.size(0)), o).to(torch::kLong));
        }
        torch::NoGradGuard no_grad;
        const torch::Tensor e = evaluator->EmbedMotion(many);
        for (int a = 0; a < 5; ++a) {
          for (int b = a + 1; b < 5; ++b) mdist += (e[a] - e[b]).norm().item<double>(), ++pairs;
        }
      }
      mmod.v.push_back(mdist / std::max(1, pairs));
    }
    const train::GenerationScores base = train::ScoreMotions(*evaluator, retrieved, text, real, 300);
    auto ci = [&](const Stat& x, int d = 3) {
      return F(x.mean(), d) + " ± " + F(1.96 * x.sd() / std::sqrt(static_cast<double>(x.v.size())), d);
    };
    md << "\nText-motion metrics on the test split (" << test.size() << " clips, " << what
       << "), scored by the project's evaluator (contrastive; a 2-block transformer over the "
       << "tokenizer's quantised latents and an MLP over the sentence embedding, 64-D, trained "
       << steps << " steps on the training clips here; " << repeats << " runs, mean ± 95% interval; "
       << "R-precision over pools of 32):\n\n"
       << "| motion | R-precision top-1 | top-2 | top-3 | FID | MM-Dist | diversity | multimodality |\n"
       << "|---|---|---|---|---|---|---|---|\n"
       << "| real test motion | " << ci(r1) << " | " << ci(r2) << " | " << ci(r3) << " | " << ci(fid)
       << " (half vs half) | " << ci(mm) << " | " << ci(div) << " | - |\n"
       << "| generator | " << ci(g1) << " | " << ci(g2) << " | " << ci(g3) << " | " << ci(gfid)
       << " | " << ci(gmm) << " | " << ci(gdiv) << " | " << ci(mmod) << " |\n"
       << "| retrieval baseline (training clip of the nearest caption) | " << F(base.r1, 3) << " | "
       << F(base.r2, 3) << " | " << F(base.r3, 3) << " | " << F(base.fid, 3) << " | "
       << F(base.mm_dist, 3) << " | " << F(base.diversity, 3) << " | - |\n";
  };
  score(first_captions, "each with its first caption");
  if (!paraphrases_path.empty()) {
    auto paraphrases = ReadParaphrases(paraphrases_path);
    if (!paraphrases.ok()) return paraphrases.status();
    std::vector<std::string> texts;
    for (int i : test) {
      const auto found = paraphrases->find(tokens->sequences[i].file);
      if (found == paraphrases->end()) {
        return Status::Error(paraphrases_path + ": no paraphrase of the test clip " + tokens->sequences[i].file);
      }
      texts.push_back(found->second);
    }
    auto embedded = encoder->Embed(texts);
    if (!embedded.ok()) return embedded.status().WithPrefix(paraphrases_path);
    const torch::Tensor rows = torch::tensor(*embedded).view({static_cast<int64_t>(texts.size()), -1});
    std::vector<torch::Tensor> paraphrased;
    for (int64_t k = 0; k < rows.size(0); ++k) paraphrased.push_back(rows[k]);
    score(paraphrased, "each asked for with its hand-written paraphrase from " + paraphrases_path +
                           "; the evaluator and the retrieval baseline see the paraphrase too");
  }
  std::istringstream lines(log.str());
  std::string last, line;
  while (std::getline(lines, line)) last = line;
  md << "\nEvaluator training, last line: `" << last << "`.\n";
  return Status::Ok();
}

}  // namespace

int RunEvalGenerator(const std::vector<std::string>& args) {
  const char who[] = "anyrig eval generator";
  const std::vector<OptionSpec> specs = {
      {"--model", "", "MODEL", "generator (default " + generator::DefaultGeneratorPath() + ")"},
      {"--tokenizer", "", "MODEL", "its tokenizer (default " + pipeline::DefaultTokenizerPath() + ")"},
      {"--seeds", "", "N", "samples per prompt (default 8)"},
      {"--seconds", "", "S", "length of each probe clip (default 4)"},
      {"--threads", "", "T", "LibTorch threads (default 2)"},
      {"--wolf", "", "R.bvh", "the zero-shot quadruped (default the shared data's Wolf__Walk.bvh)"},
      {"--out-dir", "", "DIR", "write the seed-0 clip of every prompt there (for pictures)"},
      {"-o", "-o", "FILE.md", "also write the tables to this file"},
      {"--metrics", "", "", "also train the text-motion evaluator and score the test split"},
      {"--repeats", "", "N", "generation runs for the metrics' confidence intervals (default 3)"},
      {"--evaluator-steps", "", "N", "training steps of the evaluator (default 1500)"},
      {"--cache", "", "FILE", "feature cache of the manifest's train and test clips"},
      {"--paraphrases", "", "FILE", "with --metrics, also the test clips asked for in these words (JSONL)"},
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
  if (!ParseInteger(p->Get("--seeds", "8"), 1, 1 << 20, &seeds) ||
      !ParseInteger(p->Get("--threads", "2"), 1, 1024, &threads) ||
      !ParseNumber(p->Get("--seconds", "4"), &seconds) || !(seconds > 0 && seconds <= 60)) {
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
  auto codec = pipeline::MotionCodec::Load(p->Get("--tokenizer", pipeline::DefaultTokenizerPath()),
                                           encoder->get());
  if (!codec.ok()) {
    std::cerr << who << ": " << codec.status().message() << "\n";
    return kExitInput;
  }
  auto gen = pipeline::MotionGenerator::Load(p->Get("--model", generator::DefaultGeneratorPath()),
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
  std::map<std::string, pipeline::PreparedRig> rigs;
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
      pipeline::GenerateRequest req;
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
  if (p->Has("--metrics")) {
    int repeats = 3, steps = 1500;
    if (!ParseInteger(p->Get("--repeats", "3"), 1, 1 << 20, &repeats) ||
        !ParseInteger(p->Get("--evaluator-steps", "1500"), 1, 1 << 30, &steps)) {
      std::cerr << who << ": --repeats and --evaluator-steps need positive integers\n";
      return kExitUsage;
    }
    Status s = Metrics(**codec, **gen, encoder->get(), p->Get("--cache"), repeats, steps,
                       p->Get("--paraphrases"), md);
    if (!s.ok()) {
      std::cerr << who << ": " << s.message() << "\n";
      return kExitInput;
    }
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
      pipeline::GenerateRequest req;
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
