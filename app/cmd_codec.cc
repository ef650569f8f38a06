// `anyrig tokenize | detokenize | reconstruct | retarget`: the tokenizer on BVH files.
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "app/cli_args.h"
#include "app/command.h"
#include "pipeline/motion_codec.h"
#include "pipeline/tokens_file.h"
#include "skeleton/bvh.h"
#include "skeleton/glb_writer.h"
#include "skeleton/scene_file.h"
#include "skeleton/manifest.h"
#include "text/sentence_encoder.h"

namespace {

using anyrig::Result;
using anyrig::Status;
using anyrig::app::OptionSpec;
using anyrig::app::ParsedArgs;
using anyrig::pipeline::MotionCodec;

constexpr int kExitInput = 1, kExitUsage = 2;

std::vector<OptionSpec> CommonOptions() {
  return {
      {"--model", "", "MODEL", "tokenizer model (default " + anyrig::pipeline::DefaultTokenizerPath() + ")"},
      {"--threads", "", "T", "LibTorch threads (default 2)"},
      {"--profiles", "", "DIR", "rig profiles (default " + anyrig::pipeline::DefaultProfilesDir() + ")"},
  };
}

std::vector<OptionSpec> With(std::vector<OptionSpec> extra) {
  for (const OptionSpec& o : CommonOptions()) extra.push_back(o);
  return extra;
}

struct Session {
  std::unique_ptr<anyrig::text::SentenceEncoder> encoder;
  std::unique_ptr<MotionCodec> codec;
};

// Loads the encoder and the model named by --model: 0, or the exit code after printing why
// (a bad --threads is a usage error, a model that does not load an input error).
int Open(const ParsedArgs& p, const std::string& who, Session* s) {
  int threads = 2;
  if (p.Has("--threads")) {
    if (!anyrig::app::ParseInteger(p.Get("--threads"), 1, 1024, &threads)) {
      std::cerr << who << ": --threads needs a positive integer\n";
      return kExitUsage;
    }
  }
  anyrig::text::SetTorchThreads(threads);
  auto encoder = anyrig::text::SentenceEncoder::Load(anyrig::text::DefaultWeightsPath());
  if (!encoder.ok()) {
    std::cerr << who << ": sentence encoder: " << encoder.status().message() << "\n";
    return kExitInput;
  }
  s->encoder = std::move(encoder).value();
  auto codec = MotionCodec::Load(p.Get("--model", anyrig::pipeline::DefaultTokenizerPath()),
                                 s->encoder.get(), p.Get("--profiles"));
  if (!codec.ok()) {
    std::cerr << who << ": " << codec.status().message() << "\n";
    return kExitInput;
  }
  s->codec = std::move(codec).value();
  return 0;
}

bool Parse(const std::vector<std::string>& args, size_t first, const std::vector<OptionSpec>& specs,
           const std::string& usage, ParsedArgs* out, int* exit_code) {
  auto parsed = anyrig::app::ParseArgs(args, first, specs);
  if (!parsed.ok()) {
    std::cerr << "anyrig " << args[0] << ": " << parsed.status().message() << "\n" << usage;
    *exit_code = kExitUsage;
    return false;
  }
  if (parsed->help) {
    std::cout << usage << "\noptions:\n";
    anyrig::app::PrintOptions(std::cout, specs);
    *exit_code = 0;
    return false;
  }
  *out = std::move(parsed).value();
  return true;
}

// `motion` on the rig read from `rig_path` to `path`: BVH, or a .glb copy of a .glb rig with
// the motion added as the animation `name`.
int WriteMotion(const std::string& who, const std::string& path, const std::string& rig_path,
                const anyrig::Skeleton& skeleton, const Result<anyrig::Motion>& motion,
                const std::string& name) {
  if (!motion.ok()) {
    std::cerr << who << ": " << motion.status().message() << "\n";
    return kExitInput;
  }
  const Status s = anyrig::WriteMotionFile(path, rig_path, skeleton, *motion, name);
  if (!s.ok()) {
    std::cerr << who << ": " << s.message() << "\n";
    return kExitInput;
  }
  std::cerr << "wrote " << path << " (" << motion->num_frames << " frames at " << motion->fps
            << " fps)\n";
  return 0;
}

// ---- tokenize

const char kTokenizeUsage[] =
    "usage: anyrig tokenize IN.bvh -o TOKENS.h5 [options]\n"
    "       anyrig tokenize --manifest M [--split S] -o CORPUS.h5 [--resume] [options]\n"
    "  6 layers of motion tokens per clip: HDF5 group clips/<file> with `tokens` int32 [T', 6]\n";

anyrig::pipeline::TokenClip MakeTokenClip(const MotionCodec& codec,
                                          const anyrig::pipeline::PreparedClip& clip,
                                          const torch::Tensor& tokens, const std::string& source) {
  anyrig::pipeline::TokenClip c;
  c.name = anyrig::pipeline::TokenGroupName(source);
  c.source = source;
  c.fps = clip.source_fps;
  c.frames = clip.source_motion.num_frames;
  c.model_frames = clip.features.features.num_frames;
  c.rig_hash = clip.target.hash;
  c.tokens = tokens;
  return c;
}

anyrig::pipeline::TokensFile EmptyTokensFile(const MotionCodec& codec) {
  anyrig::pipeline::TokensFile f;
  const auto& cfg = codec.model().config();
  f.model_hash = codec.model_hash();
  f.layers = cfg.bottleneck.layers;
  f.codebook_size = cfg.bottleneck.codebook_size;
  f.downsample = cfg.bottleneck.downsample;
  f.model_fps = cfg.data.fps;
  return f;
}

// A manifest clip's name in a tokens file: its path relative to the manifest's folder (an
// absolute entry inside that folder is made relative; one outside keeps its file name), so a
// tokens file never carries this machine's paths.
std::string ClipName(const std::string& manifest_path, const std::string& file) {
  namespace fs = std::filesystem;
  if (!fs::path(file).is_absolute()) return file;
  const fs::path base = fs::absolute(fs::path(manifest_path)).parent_path();
  const fs::path rel = fs::path(file).lexically_relative(base);
  if (!rel.empty() && rel.native().rfind("..", 0) != 0) return rel.string();
  return fs::path(file).filename().string();
}

int RunTokenize(const std::vector<std::string>& args) {
  const auto specs = With({{"-o", "-o", "OUT.h5", "output tokens file (required)"},
                           {"--manifest", "", "FILE", "tokenize every clip of a manifest split"},
                           {"--split", "", "S", "manifest split (default train)"},
                           {"--resume", "", "", "continue an interrupted --manifest run"},
                           {"--save-every", "", "S", "seconds between progress saves in OUT.partial (default 20)"}});
  ParsedArgs p;
  int code = 0;
  if (!Parse(args, 1, specs, kTokenizeUsage, &p, &code)) return code;
  const std::string out = p.Get("-o");
  if (out.empty()) {
    std::cerr << "anyrig tokenize: -o OUT.h5 is required\n" << kTokenizeUsage;
    return kExitUsage;
  }
  const bool manifest = p.Has("--manifest");
  if (manifest == (p.positional.size() == 1) || p.positional.size() > 1) {
    std::cerr << "anyrig tokenize: give one IN.bvh or --manifest M\n" << kTokenizeUsage;
    return kExitUsage;
  }
  Session s;
  if (const int e = Open(p, "anyrig tokenize", &s)) return e;
  anyrig::pipeline::TokensFile file = EmptyTokensFile(*s.codec);
  if (!manifest) {
    auto clip = s.codec->PrepareClip(p.positional[0]);
    if (!clip.ok()) {
      std::cerr << "anyrig tokenize: " << clip.status().message() << "\n";
      return kExitInput;
    }
    auto tokens = s.codec->Tokenize(*clip);
    if (!tokens.ok()) {
      std::cerr << "anyrig tokenize: " << tokens.status().message() << "\n";
      return kExitInput;
    }
    // Named by the file's name, not its path on this machine.
    file.clips.push_back(MakeTokenClip(*s.codec, *clip, *tokens,
                                       std::filesystem::path(p.positional[0]).filename().string()));
    const Status w = anyrig::pipeline::WriteTokensFile(out, file);
    if (!w.ok()) {
      std::cerr << "anyrig tokenize: " << w.message() << "\n";
      return kExitInput;
    }
    std::cerr << "wrote " << out << ": " << tokens->size(0) << " x " << tokens->size(1)
              << " tokens\n";
    return 0;
  }
  const std::string manifest_path = p.Get("--manifest");
  const std::string split = p.Get("--split", "train");
  auto entries = anyrig::ReadManifest(manifest_path);
  if (!entries.ok()) {
    std::cerr << "anyrig tokenize: " << entries.status().message() << "\n";
    return kExitInput;
  }
  std::vector<anyrig::ManifestEntry> selected;
  for (const auto& e : *entries) {
    if (e.split == split) selected.push_back(e);
  }
  if (selected.empty()) {
    std::cerr << "anyrig tokenize: " << manifest_path << ": no clip in split '" << split << "'\n";
    return kExitInput;
  }
  // Progress survives a kill in OUT.partial (written atomically every 20 s); --resume reads it.
  const std::string partial = out + ".partial";
  double save_every = 20;
  if (!anyrig::app::ParseNumber(p.Get("--save-every", "20"), &save_every) || save_every < 0) {
    std::cerr << "anyrig tokenize: --save-every needs seconds >= 0, got '" << p.Get("--save-every") << "'\n";
    return kExitUsage;
  }
  std::map<std::string, bool> done;
  if (p.Has("--resume") && access(partial.c_str(), R_OK) == 0) {
    auto previous = anyrig::pipeline::ReadTokensFile(partial);
    if (!previous.ok()) {
      std::cerr << "anyrig tokenize: --resume: " << previous.status().message() << "\n";
      return kExitInput;
    }
    if (previous->model_hash != file.model_hash) {
      std::cerr << "anyrig tokenize: --resume: " << partial << " was made by another model\n";
      return kExitInput;
    }
    file.clips = previous->clips;
    for (const auto& c : file.clips) done[c.source] = true;
    std::cerr << "resuming: " << file.clips.size() << " clips already tokenized\n";
  }
  auto last_save = std::chrono::steady_clock::now();
  size_t index = 0;
  for (const auto& e : selected) {
    ++index;
    if (done.count(ClipName(manifest_path, e.file))) continue;
    auto clip = s.codec->PrepareClip(anyrig::ManifestClipPath(manifest_path, e));
    if (!clip.ok()) {
      std::cerr << "\nanyrig tokenize: " << clip.status().message() << "\n";
      return kExitInput;
    }
    auto tokens = s.codec->Tokenize(*clip);
    if (!tokens.ok()) {
      std::cerr << "\nanyrig tokenize: " << tokens.status().message() << "\n";
      return kExitInput;
    }
    anyrig::pipeline::TokenClip c =
        MakeTokenClip(*s.codec, *clip, *tokens, ClipName(manifest_path, e.file));
    c.captions = e.captions;
    file.clips.push_back(std::move(c));
    const int width = 30, filled = static_cast<int>(width * index / selected.size());
    std::cerr << "\r[" << std::string(filled, '#') << std::string(width - filled, ' ') << "] "
              << index << "/" << selected.size() << " " << e.file.substr(0, 40)
              << std::string(10, ' ') << std::flush;
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - last_save).count() >= save_every) {
      const Status w = anyrig::pipeline::WriteTokensFile(partial, file);
      if (!w.ok()) std::cerr << "\nanyrig tokenize: progress not saved: " << w.message() << "\n";
      last_save = now;
    }
  }
  std::cerr << "\n";
  const Status w = anyrig::pipeline::WriteTokensFile(out, file);
  if (!w.ok()) {
    std::cerr << "anyrig tokenize: " << w.message() << "\n";
    return kExitInput;
  }
  std::remove(partial.c_str());
  std::cerr << "wrote " << out << ": " << file.clips.size() << " clips\n";
  return 0;
}

// ---- detokenize

const char kDetokenizeUsage[] =
    "usage: anyrig detokenize TOKENS.h5 --rig R.bvh -o OUT.bvh [--clip NAME] [options]\n"
    "  decodes tokens onto any rig (its own names, channel orders and End Sites)\n";

int RunDetokenize(const std::vector<std::string>& args) {
  const auto specs = With({{"--rig", "", "R.bvh", "target rig (motion optional) (required)"},
                           {"-o", "-o", "OUT.bvh", "output BVH (required)"},
                           {"--clip", "", "NAME", "which clip of the file (default: the only one)"},
                           {"--fps", "", "F", "output frame rate (default: the source clip's)"}});
  ParsedArgs p;
  int code = 0;
  if (!Parse(args, 1, specs, kDetokenizeUsage, &p, &code)) return code;
  if (p.positional.size() != 1 || !p.Has("--rig") || !p.Has("-o")) {
    std::cerr << "anyrig detokenize: needs TOKENS.h5, --rig and -o\n" << kDetokenizeUsage;
    return kExitUsage;
  }
  auto file = anyrig::pipeline::ReadTokensFile(p.positional[0]);
  if (!file.ok()) {
    std::cerr << "anyrig detokenize: " << file.status().message() << "\n";
    return kExitInput;
  }
  if (file->clips.empty()) {
    std::cerr << "anyrig detokenize: " << p.positional[0] << ": no clip in the file\n";
    return kExitInput;
  }
  const anyrig::pipeline::TokenClip* clip = nullptr;
  if (p.Has("--clip")) {
    for (const auto& c : file->clips) {
      const std::string want = p.Get("--clip");
      if (c.name == want || c.source == want ||
          c.source == std::filesystem::path(want).filename().string()) {
        clip = &c;
      }
    }
    if (clip == nullptr) {
      std::cerr << "anyrig detokenize: " << p.positional[0] << ": no clip '" << p.Get("--clip")
                << "'\n";
      return kExitInput;
    }
  } else if (file->clips.size() == 1) {
    clip = &file->clips[0];
  } else {
    std::cerr << "anyrig detokenize: " << p.positional[0] << " holds " << file->clips.size()
              << " clips; pick one with --clip (e.g. " << file->clips[0].source << ")\n";
    return kExitUsage;
  }
  Session s;
  if (const int e = Open(p, "anyrig detokenize", &s)) return e;
  if (file->model_hash != s.codec->model_hash()) {
    std::cerr << "anyrig detokenize: " << p.positional[0] << " was made by another model (hash "
              << file->model_hash << ", this model " << s.codec->model_hash()
              << "); decode it with the model that made it (--model)\n";
    return kExitInput;
  }
  auto rig = s.codec->PrepareRig(p.Get("--rig"));
  if (!rig.ok()) {
    std::cerr << "anyrig detokenize: " << rig.status().message() << "\n";
    return kExitInput;
  }
  double fps = clip->fps;
  if (p.Has("--fps")) {
    if (!anyrig::app::ParseNumber(p.Get("--fps"), &fps) || !(fps > 0 && fps <= 1000)) {
      std::cerr << "anyrig detokenize: --fps needs a number in (0, 1000]\n";
      return kExitUsage;
    }
  }
  // The source clip's frames, or at another rate as many as span the same time.
  const int frames = clip->frames > 0 && clip->fps > 0
                         ? static_cast<int>(std::lround(clip->frames * fps / clip->fps))
                         : -1;
  return WriteMotion("anyrig detokenize", p.Get("-o"), p.Get("--rig"), rig->source,
                     s.codec->Detokenize(clip->tokens, *rig, fps,
                                         static_cast<int>(clip->model_frames), frames),
                     "anyrig " + clip->name);
}

// ---- reconstruct and retarget

int RunReconstruct(const std::vector<std::string>& args) {
  const char usage[] =
      "usage: anyrig reconstruct IN.bvh -o OUT.bvh [options]\n"
      "  encodes, quantises and decodes a clip on its own rig (windows of 64 frames, blended);\n"
      "  IN may be a character (.glb .gltf .fbx .dae), OUT a .glb copy of a .glb IN\n";
  const auto specs = With({{"-o", "-o", "OUT.bvh", "output BVH or .glb (required)"},
                           {"--clip", "", "NAME", "the clip of a character file (default: its first)"}});
  ParsedArgs p;
  int code = 0;
  if (!Parse(args, 1, specs, usage, &p, &code)) return code;
  if (p.positional.size() != 1 || !p.Has("-o")) {
    std::cerr << "anyrig reconstruct: needs IN.bvh and -o OUT.bvh\n" << usage;
    return kExitUsage;
  }
  Session s;
  if (const int e = Open(p, "anyrig reconstruct", &s)) return e;
  auto clip = s.codec->PrepareClip(p.positional[0], p.Get("--clip"));
  if (!clip.ok()) {
    std::cerr << "anyrig reconstruct: " << clip.status().message() << "\n";
    return kExitInput;
  }
  if (anyrig::IsSceneFile(p.positional[0])) std::cerr << clip->target.read_note << "\n";
  return WriteMotion("anyrig reconstruct", p.Get("-o"), p.positional[0], clip->target.source,
                     s.codec->Reconstruct(*clip), "anyrig reconstruction");
}

int RunRetarget(const std::vector<std::string>& args) {
  const char usage[] =
      "usage: anyrig retarget SRC.bvh --rig TARGET.bvh -o OUT.bvh [options]\n"
      "  motion of any rig onto any other (a human walk onto a fox, a fox trot onto a human);\n"
      "  SRC and TARGET may be characters (.glb .gltf .fbx .dae), OUT a .glb copy of a .glb TARGET\n";
  const auto specs = With({{"--rig", "", "TARGET.bvh", "target rig (motion optional) (required)"},
                           {"-o", "-o", "OUT.bvh", "output BVH or .glb (required)"},
                           {"--clip", "", "NAME", "the clip of a character SRC (default: its first)"}});
  ParsedArgs p;
  int code = 0;
  if (!Parse(args, 1, specs, usage, &p, &code)) return code;
  if (p.positional.size() != 1 || !p.Has("--rig") || !p.Has("-o")) {
    std::cerr << "anyrig retarget: needs SRC.bvh, --rig TARGET.bvh and -o OUT.bvh\n" << usage;
    return kExitUsage;
  }
  Session s;
  if (const int e = Open(p, "anyrig retarget", &s)) return e;
  auto clip = s.codec->PrepareClip(p.positional[0], p.Get("--clip"));
  if (!clip.ok()) {
    std::cerr << "anyrig retarget: " << clip.status().message() << "\n";
    return kExitInput;
  }
  if (anyrig::IsSceneFile(p.positional[0])) std::cerr << clip->target.read_note << "\n";
  auto rig = s.codec->PrepareRig(p.Get("--rig"));
  if (!rig.ok()) {
    std::cerr << "anyrig retarget: " << rig.status().message() << "\n";
    return kExitInput;
  }
  const std::string source_name = std::filesystem::path(p.positional[0]).stem().string();
  return WriteMotion("anyrig retarget", p.Get("-o"), p.Get("--rig"), rig->source,
                     s.codec->Retarget(*clip, *rig), "retargeted " + source_name);
}

const anyrig::app::CommandRegistration kTokenize{"tokenize", "BVH -> motion tokens", RunTokenize};
const anyrig::app::CommandRegistration kDetokenize{"detokenize", "tokens -> BVH", RunDetokenize};
const anyrig::app::CommandRegistration kReconstruct{"reconstruct", "BVH -> tokens -> BVH",
                                                    RunReconstruct};
const anyrig::app::CommandRegistration kRetarget{"retarget", "motion onto another rig", RunRetarget};

}  // namespace
