// `anyrig eval prompts PROMPTS.tsv --human A.bvh,B.bvh --creature C.bvh,...`: the plain-language
// benchmark. Each prompt of the table (train/prompt_benchmark.h) is generated on every rig of
// its kind with each seed, measured, and checked; the report gives the pass rates by kind and
// by check, how much the other side moves on the side prompts, and every verdict.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "app/cli_args.h"
#include "app/eval_generator.h"
#include "pipeline/motion_codec.h"
#include "pipeline/models.h"
#include "pipeline/motion_generator.h"
#include "skeleton/file_io.h"
#include "text/sentence_encoder.h"
#include "train/generator_probes.h"
#include "train/prompt_benchmark.h"

namespace anyrig::app {
namespace {

constexpr int kExitInput = 1, kExitUsage = 2;

std::string F(double v, int digits = 2) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream o;
  o << std::fixed << std::setprecision(digits) << v;
  return o.str();
}

std::vector<std::string> SplitCommas(const std::string& s) {
  std::vector<std::string> out;
  std::string part;
  std::istringstream in(s);
  while (std::getline(in, part, ',')) {
    if (!part.empty()) out.push_back(part);
  }
  return out;
}

std::string Percent(int passed, int total) {
  return total == 0 ? "-" : std::to_string(passed) + "/" + std::to_string(total) + " (" +
                                F(100.0 * passed / total, 0) + " %)";
}

}  // namespace

int RunEvalPrompts(const std::vector<std::string>& args) {
  const char usage[] =
      "usage: anyrig eval prompts PROMPTS.tsv --human A.bvh[,B.bvh...] --creature C.bvh[,...]\n"
      "                           [--seeds N] [--seconds S] [-o REPORT.md] [--tokenizer M]\n"
      "                           [--generator M] [--threads T]\n"
      "  every prompt generated on each rig of its kind with seeds 0..N-1 and checked\n"
      "  (bench/plain_language/README.md)\n";
  const std::vector<OptionSpec> specs = {
      {"--human", "", "FILES", "human rigs, comma-separated BVH files"},
      {"--creature", "", "FILES", "creature rigs, comma-separated BVH files"},
      {"--seeds", "", "N", "seeds per prompt and rig (default 2)"},
      {"--seconds", "", "S", "clip length (default: the generator's estimate, at least 3 s)"},
      {"-o", "-o", "FILE", "also write the report (Markdown) to FILE"},
      {"--tokenizer", "", "MODEL", "tokenizer (default " + pipeline::DefaultTokenizerPath() + ")"},
      {"--generator", "", "MODEL", "generator (default " + generator::DefaultGeneratorPath() + ")"},
      {"--threads", "", "T", "LibTorch threads (default 2)"},
  };
  auto p = ParseArgs(args, 2, specs);
  if (!p.ok() || p->help || p->positional.size() != 1) {
    if (!p.ok()) std::cerr << "anyrig eval prompts: " << p.status().message() << "\n";
    (p.ok() && p->help ? std::cout : std::cerr) << usage << "\noptions:\n";
    PrintOptions(p.ok() && p->help ? std::cout : std::cerr, specs);
    return p.ok() && p->help ? 0 : kExitUsage;
  }
  int threads = 2, seeds = 2;
  double seconds = 0;
  if ((p->Has("--threads") && !ParseInteger(p->Get("--threads"), 1, 256, &threads)) ||
      (p->Has("--seeds") && !ParseInteger(p->Get("--seeds"), 1, 100, &seeds)) ||
      (p->Has("--seconds") && (!ParseNumber(p->Get("--seconds"), &seconds) || !(seconds > 0 && seconds <= 60)))) {
    std::cerr << "anyrig eval prompts: --threads needs an integer in [1, 256], --seeds in [1, 100], "
                 "--seconds a number in (0, 60]\n";
    return kExitUsage;
  }
  const std::map<std::string, std::vector<std::string>> rig_files = {
      {"human", SplitCommas(p->Get("--human", ""))}, {"creature", SplitCommas(p->Get("--creature", ""))}};
  if (rig_files.at("human").empty() && rig_files.at("creature").empty()) {
    std::cerr << "anyrig eval prompts: give rigs with --human and/or --creature\n";
    return kExitUsage;
  }
  auto cases = train::ReadPromptTable(p->positional[0]);
  if (!cases.ok()) {
    std::cerr << "anyrig eval prompts: " << cases.status().message() << "\n";
    return kExitInput;
  }
  text::SetTorchThreads(threads);
  auto models = pipeline::LoadModels(p->Get("--tokenizer"), p->Get("--generator"));
  if (!models.ok()) {
    std::cerr << "anyrig eval prompts: " << models.status().message() << "\n";
    return kExitInput;
  }
  pipeline::MotionCodec* codec = models->codec.get();
  pipeline::MotionGenerator* gen = models->generator.get();
  if (gen == nullptr) {
    std::cerr << "anyrig eval prompts: " << models->generator_status.message() << "\n";
    return kExitInput;
  }
  // The rigs, each prepared once.
  std::map<std::string, pipeline::PreparedRig> rigs;
  std::map<std::string, std::string> kind_of;
  std::vector<std::string> rig_order;
  for (const auto& [kind, files] : rig_files) {
    for (const std::string& file : files) {
      auto rig = codec->PrepareRig(file);
      if (!rig.ok()) {
        std::cerr << "anyrig eval prompts: " << rig.status().message() << "\n";
        return kExitInput;
      }
      const std::string name = std::filesystem::path(file).stem().string();
      rigs.emplace(name, std::move(rig).value());
      kind_of[name] = kind;
      rig_order.push_back(name);
    }
  }
  std::vector<train::PromptRun> runs;
  int failures = 0;
  for (size_t c = 0; c < cases->size(); ++c) {
    const train::PromptCase& pc = (*cases)[c];
    std::cerr << "\reval prompts: " << c + 1 << "/" << cases->size() << std::flush;
    for (const std::string& name : rig_order) {
      if (kind_of[name] != pc.rig_kind) continue;
      for (int seed = 0; seed < seeds; ++seed) {
        pipeline::GenerateRequest request;
        request.text = pc.prompt;
        request.seed = static_cast<uint64_t>(seed);
        request.seconds = seconds;
        auto out = gen->Generate(request, rigs.at(name));
        if (seconds <= 0 && out.ok() && out->seconds < 3) {
          // the estimate, but long enough for a turn or a sit to show
          request.seconds = 3;
          out = gen->Generate(request, rigs.at(name));
        }
        auto measured = out.ok() ? train::MeasureMotion(rigs.at(name), out->motion)
                                 : Result<train::MotionProbe>(out.status());
        if (!measured.ok()) {
          std::cerr << "\nanyrig eval prompts: " << pc.id << " on " << name << ": "
                    << measured.status().message() << "\n";
          ++failures;
          continue;
        }
        runs.push_back({static_cast<int>(c), name, seed, *measured});
      }
    }
  }
  std::cerr << "\n";
  const std::vector<train::PromptVerdict> verdicts = train::ScorePrompts(*cases, runs);

  std::ostringstream md;
  md << "| rig kind | rigs | verdicts (prompt x rig x seed) | passed |\n|---|---|---|---|\n";
  for (const char* kind : {"human", "creature"}) {
    int passed = 0, total = 0;
    for (const auto& v : verdicts) {
      if ((*cases)[v.case_index].rig_kind != kind) continue;
      ++total;
      passed += v.passed;
    }
    std::string names;
    for (const std::string& n : rig_order) {
      if (kind_of[n] == kind) names += (names.empty() ? "" : ", ") + n;
    }
    md << "| " << kind << " | " << names << " | " << total << " | " << Percent(passed, total) << " |\n";
  }
  md << "\n| check | rig kind | passed |\n|---|---|---|\n";
  std::map<std::pair<std::string, std::string>, std::pair<int, int>> by_check;
  for (const auto& v : verdicts) {
    auto& [passed, total] = by_check[{(*cases)[v.case_index].check, (*cases)[v.case_index].rig_kind}];
    passed += v.passed;
    ++total;
  }
  for (const auto& [key, count] : by_check) {
    md << "| " << key.first << " | " << key.second << " | " << Percent(count.first, count.second) << " |\n";
  }
  // The side prompts: how much the other side moves, relative to the named one.
  double ratio_sum = 0;
  int ratio_n = 0;
  for (const auto& r : runs) {
    const train::PromptCase& pc = (*cases)[r.case_index];
    if (pc.check != "hand_side" && pc.check != "foot_side") continue;
    const bool hand = pc.check == "hand_side";
    const double l = hand ? r.probe.left_hand_lift : r.probe.left_foot_lift;
    const double rr = hand ? r.probe.right_hand_lift : r.probe.right_foot_lift;
    const double named = pc.expect == "left" ? l : rr, other = pc.expect == "left" ? rr : l;
    if (named > 1e-6 && other >= 0) ratio_sum += other / named, ++ratio_n;
  }
  md << "\nSide prompts: the other hand or foot lifts " << F(ratio_n ? ratio_sum / ratio_n : NAN)
     << "x as much as the named one on average (" << ratio_n << " clips; target under 0.33).\n";
  md << "\n| id | prompt | check | expect | rig | seed | passed | measured |\n|---|---|---|---|---|---|---|---|\n";
  for (const auto& v : verdicts) {
    const train::PromptCase& pc = (*cases)[v.case_index];
    md << "| " << pc.id << " | " << pc.prompt << " | " << pc.check << " | " << pc.expect << " | "
       << v.rig << " | " << v.seed << " | " << (v.passed ? "yes" : "no") << " | " << v.measured << " |\n";
  }
  if (failures > 0) md << "\n" << failures << " generations failed (see stderr).\n";
  std::cout << md.str();
  if (p->Has("-o")) {
    Status s = WriteFileAtomically(p->Get("-o"), md.str());
    if (!s.ok()) {
      std::cerr << "anyrig eval prompts: " << s.message() << "\n";
      return kExitInput;
    }
  }
  return failures > 0 ? kExitInput : 0;
}

}  // namespace anyrig::app
