// `anyrig generate`: text -> motion on any rig with the shipped (or given) generator and its
// tokenizer. One prompt from the options, or many from a file (--prompts).
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "app/cli_args.h"
#include "app/command.h"
#include "pipeline/motion_codec.h"
#include "pipeline/motion_generator.h"
#include "skeleton/bvh.h"
#include "skeleton/glb_writer.h"
#include "skeleton/scene_file.h"
#include "text/sentence_encoder.h"

namespace {

using anyrig::Result;
using anyrig::Status;
using anyrig::app::OptionSpec;
using anyrig::app::ParseNumber;
using anyrig::app::ParsedArgs;

constexpr int kExitInput = 1, kExitUsage = 2;

const char kUsage[] =
    "usage: anyrig generate --text T --rig R.bvh -o OUT.bvh [options]\n"
    "       anyrig generate --prompts FILE [options]\n"
    "  text -> 6 layers of motion tokens -> motion on the rig (its names, channel orders, fps)\n"
    "  FILE: one prompt per line, 'text | rig.bvh | seconds | out.bvh' (seconds may be empty:\n"
    "  the length estimator decides); '#' starts a comment line\n";

std::vector<OptionSpec> Options() {
  return {
      {"--text", "", "T", "what the motion is, e.g. \"a fox gallops\""},
      {"--rig", "", "R.bvh", "the rig to animate: any BVH (motion optional) or character (.glb .gltf .fbx .dae)"},
      {"-o", "-o", "OUT.bvh", "output BVH, or .glb: a copy of a .glb rig with the motion added"},
      {"--seconds", "", "S", "length in (0, 60] (default: estimated from the text)"},
      {"--prompts", "", "FILE", "many prompts, one per line (see above)"},
      {"--seed", "", "N", "seed of the sampling (default 0)"},
      {"--cfg", "", "W", "classifier-free guidance scale (default: the model's)"},
      {"--steps", "", "K", "decoding steps of the masked transformer (default: the model's)"},
      {"--temperature", "", "T", "sampling temperature (default: the model's)"},
      {"--model", "", "MODEL", "generator (default " + anyrig::generator::DefaultGeneratorPath() + ")"},
      {"--tokenizer", "", "MODEL", "its tokenizer (default " + anyrig::pipeline::DefaultTokenizerPath() + ")"},
      {"--threads", "", "T", "LibTorch threads (default 2)"},
      {"--profiles", "", "DIR", "rig profiles (default " + anyrig::pipeline::DefaultProfilesDir() + ")"},
      {"--verbose", "", "", "also print how long loading each model and preparing each rig took"},
  };
}

struct Prompt {
  std::string where;  // "--text" or "FILE:LINE"
  std::string text, rig, output;
  double seconds = 0;
};

std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t\r\n") - a + 1);
}

// Checks what can be checked before any model is loaded: text, seconds, rig readable.
Status CheckPrompt(const Prompt& p) {
  if (Trim(p.text).empty()) return Status::Error(p.where + ": the text is empty");
  if (p.text.size() > anyrig::pipeline::kMaxTextLength) {
    return Status::Error(p.where + ": the text has " + std::to_string(p.text.size()) +
                         " characters; at most " + std::to_string(anyrig::pipeline::kMaxTextLength));
  }
  if (p.seconds < 0 || p.seconds > anyrig::pipeline::kMaxGenerateSeconds) {
    return Status::Error(p.where + ": seconds must be in (0, 60]");
  }
  if (p.rig.empty()) return Status::Error(p.where + ": no rig");
  if (p.output.empty()) return Status::Error(p.where + ": no output file");
  std::ifstream rig(p.rig);
  if (!rig) return Status::Error(p.where + ": cannot read the rig " + p.rig);
  return Status::Ok();
}

Result<std::vector<Prompt>> ReadPrompts(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::Error(path + ": cannot read");
  std::vector<Prompt> out;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const std::string where = path + ":" + std::to_string(n);
    if (line.size() > 10 * anyrig::pipeline::kMaxTextLength) {
      return Status::Error(where + ": line of " + std::to_string(line.size()) + " bytes");
    }
    const std::string t = Trim(line);
    if (t.empty() || t[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ss(t);
    std::string part;
    while (std::getline(ss, part, '|')) f.push_back(Trim(part));
    if (f.size() != 4) {
      return Status::Error(where + ": expected 'text | rig.bvh | seconds | out.bvh', found " +
                           std::to_string(f.size()) + " field(s)");
    }
    Prompt p;
    p.where = where;
    p.text = f[0];
    p.rig = f[1];
    p.output = f[3];
    if (!f[2].empty()) {
      if (!ParseNumber(f[2], &p.seconds) || p.seconds <= 0) {
        return Status::Error(where + ": seconds '" + f[2] + "' is not a number in (0, 60]");
      }
    }
    Status s = CheckPrompt(p);
    if (!s.ok()) return s;
    out.push_back(std::move(p));
  }
  if (out.empty()) return Status::Error(path + ": no prompt in the file");
  return out;
}

int RunGenerate(const std::vector<std::string>& args) {
  const char who[] = "anyrig generate";
  const auto specs = Options();
  auto parsed = anyrig::app::ParseArgs(args, 1, specs);
  if (!parsed.ok()) {
    std::cerr << who << ": " << parsed.status().message() << "\n" << kUsage;
    return kExitUsage;
  }
  const ParsedArgs& p = *parsed;
  if (p.help) {
    std::cout << kUsage << "\noptions:\n";
    anyrig::app::PrintOptions(std::cout, specs);
    return 0;
  }
  if (!p.positional.empty()) {
    std::cerr << who << ": unexpected argument '" << p.positional[0] << "'\n" << kUsage;
    return kExitUsage;
  }
  std::vector<Prompt> prompts;
  if (p.Has("--prompts")) {
    if (p.Has("--text") || p.Has("--rig") || p.Has("-o") || p.Has("--seconds")) {
      std::cerr << who << ": --prompts takes text, rig, seconds and output from the file\n";
      return kExitUsage;
    }
    auto read = ReadPrompts(p.Get("--prompts"));
    if (!read.ok()) {
      std::cerr << who << ": " << read.status().message() << "\n";
      return kExitInput;
    }
    prompts = std::move(read).value();
  } else {
    if (!p.Has("--text") || !p.Has("--rig") || !p.Has("-o")) {
      std::cerr << who << ": needs --text, --rig and -o (or --prompts)\n" << kUsage;
      return kExitUsage;
    }
    Prompt one;
    one.where = "--text";
    one.text = p.Get("--text");
    one.rig = p.Get("--rig");
    one.output = p.Get("-o");
    if (p.Has("--seconds") && (!ParseNumber(p.Get("--seconds"), &one.seconds) || one.seconds <= 0)) {
      std::cerr << who << ": --seconds must be a number in (0, 60]\n";
      return kExitUsage;
    }
    Status s = CheckPrompt(one);
    if (!s.ok()) {
      std::cerr << who << ": " << s.message() << "\n";
      return kExitInput;
    }
    prompts.push_back(one);
  }
  anyrig::pipeline::GenerateRequest base;
  double value = 0;
  if (p.Has("--seed")) {
    if (!ParseNumber(p.Get("--seed"), &value) || value < 0 || value != std::floor(value)) {
      std::cerr << who << ": --seed needs an integer >= 0\n";
      return kExitUsage;
    }
    base.seed = static_cast<uint64_t>(value);
  }
  if (p.Has("--cfg")) {
    if (!ParseNumber(p.Get("--cfg"), &base.cfg) || base.cfg < 0 || base.cfg > 100) {
      std::cerr << who << ": --cfg needs a number in [0, 100]\n";
      return kExitUsage;
    }
  }
  if (p.Has("--steps")) {
    if (!ParseNumber(p.Get("--steps"), &value) || value < 1 || value > 100 ||
        value != std::floor(value)) {
      std::cerr << who << ": --steps needs an integer in [1, 100]\n";
      return kExitUsage;
    }
    base.steps = static_cast<int>(value);
  }
  if (p.Has("--temperature")) {
    if (!ParseNumber(p.Get("--temperature"), &base.temperature) || base.temperature <= 0 ||
        base.temperature > 10) {
      std::cerr << who << ": --temperature needs a number in (0, 10]\n";
      return kExitUsage;
    }
  }
  int threads = 2;
  if (p.Has("--threads")) {
    if (!ParseNumber(p.Get("--threads"), &value) || value < 1 || value != std::floor(value)) {
      std::cerr << who << ": --threads needs a positive integer\n";
      return kExitUsage;
    }
    threads = static_cast<int>(value);
  }
  anyrig::text::SetTorchThreads(threads);
  const bool verbose = p.Has("--verbose");
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  auto clock = Clock::now();
  auto encoder = anyrig::text::SentenceEncoder::Load(anyrig::text::DefaultWeightsPath());
  const double encoder_seconds = since(clock);
  if (!encoder.ok()) {
    std::cerr << who << ": sentence encoder: " << encoder.status().message() << "\n";
    return kExitInput;
  }
  auto codec = anyrig::pipeline::MotionCodec::Load(
      p.Get("--tokenizer", anyrig::pipeline::DefaultTokenizerPath()), encoder->get(),
      p.Get("--profiles"));
  if (!codec.ok()) {
    std::cerr << who << ": " << codec.status().message() << "\n";
    return kExitInput;
  }
  const double tokenizer_seconds = since(clock) - encoder_seconds;
  auto generator = anyrig::pipeline::MotionGenerator::Load(
      p.Get("--model", anyrig::generator::DefaultGeneratorPath()), codec->get(), encoder->get());
  if (!generator.ok()) {
    std::cerr << who << ": " << generator.status().message() << "\n";
    return kExitInput;
  }
  if (verbose) {
    // The program's own start (loading LibTorch's libraries) comes before this and is not in it.
    std::cerr << "loaded the models in " << since(clock) << " s: sentence encoder " << encoder_seconds
              << " s, tokenizer " << tokenizer_seconds << " s, generator "
              << since(clock) - encoder_seconds - tokenizer_seconds << " s\n";
  }
  int failures = 0;
  for (const Prompt& prompt : prompts) {
    const auto rig_clock = Clock::now();
    std::string note;
    auto bvh = anyrig::ReadMotionFile(prompt.rig, "", &note);
    if (bvh.ok() && anyrig::IsSceneFile(prompt.rig)) std::cerr << note << "\n";
    if (!bvh.ok()) {
      std::cerr << who << ": " << prompt.where << ": " << bvh.status().message() << "\n";
      ++failures;
      continue;
    }
    auto rig = (*codec)->PrepareRig(bvh->skeleton, bvh->motion, prompt.rig,
                                    anyrig::pipeline::DescriptionOverridesFor(prompt.rig));
    if (!rig.ok()) {
      std::cerr << who << ": " << prompt.where << ": " << rig.status().message() << "\n";
      ++failures;
      continue;
    }
    if (verbose) std::cerr << "read and prepared the rig " << prompt.rig << " in " << since(rig_clock) << " s\n";
    anyrig::pipeline::GenerateRequest request = base;
    request.text = prompt.text;
    request.seconds = prompt.seconds;
    request.fps = bvh->motion.fps > 0 ? bvh->motion.fps : 30;
    auto out = (*generator)->Generate(request, *rig);
    if (!out.ok()) {
      std::cerr << who << ": " << prompt.where << ": " << out.status().message() << "\n";
      ++failures;
      continue;
    }
    const Status s = anyrig::WriteMotionFile(prompt.output, prompt.rig, rig->source, out->motion, prompt.text);
    if (!s.ok()) {
      std::cerr << who << ": " << s.message() << "\n";
      ++failures;
      continue;
    }
    std::cerr << "wrote " << prompt.output << ": \"" << prompt.text << "\" on " << prompt.rig
              << ", " << out->seconds << " s (" << out->tokens.size(0) << " tokens), "
              << out->motion.num_frames << " frames at " << out->motion.fps << " fps; "
              << "sampling " << out->sample_seconds << " s, decoding " << out->decode_seconds
              << " s\n";
  }
  return failures == 0 ? 0 : kExitInput;
}

const anyrig::app::CommandRegistration kGenerate{"generate", "text -> motion on any rig",
                                                 RunGenerate};

}  // namespace
