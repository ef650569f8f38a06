#include "pipeline/tokens_file.h"

#include <cmath>
#include <sstream>

#include "skeleton/escape.h"
#include "tokenizer/hdf5_io.h"

namespace anyrig::pipeline {

std::string TokenGroupName(const std::string& source) {
  std::string n = source;
  for (char& c : n) {
    if (c == '/') c = '|';
  }
  return n.empty() ? "clip" : n;
}

Status WriteTokensFile(const std::string& path, const TokensFile& file) {
  auto writer = tokenizer::Hdf5Writer::Create(path);
  if (!writer.ok()) return writer.status();
  tokenizer::Hdf5Writer& w = **writer;
  Status s = w.WriteString("", "format", "anyrig-tokens");
  if (s.ok()) s = w.WriteInt("", "format_version", kTokensFormatVersion);
  if (s.ok()) s = w.WriteString("", "model_hash", file.model_hash);
  if (s.ok()) s = w.WriteInt("", "layers", file.layers);
  if (s.ok()) s = w.WriteInt("", "codebook_size", file.codebook_size);
  if (s.ok()) s = w.WriteInt("", "downsample", file.downsample);
  if (s.ok()) s = w.WriteDouble("", "model_fps", file.model_fps);
  if (s.ok()) s = w.WriteInt("", "clips", static_cast<int64_t>(file.clips.size()));
  for (const TokenClip& c : file.clips) {
    if (!s.ok()) break;
    const std::string g = "clips/" + c.name;
    s = w.WriteTensor(g + "/tokens", c.tokens.to(torch::kInt));
    if (s.ok()) s = w.WriteString(g, "source", c.source);
    if (s.ok()) s = w.WriteDouble(g, "fps", c.fps);
    if (s.ok()) s = w.WriteInt(g, "frames", c.frames);
    if (s.ok()) s = w.WriteInt(g, "model_frames", c.model_frames);
    if (s.ok()) s = w.WriteString(g, "rig_hash", c.rig_hash);
    if (s.ok()) s = w.WriteString(g, "model_hash", file.model_hash);
    std::string captions;
    for (size_t i = 0; i < c.captions.size(); ++i) captions += (i ? "\n" : "") + c.captions[i];
    if (s.ok()) s = w.WriteString(g, "captions", captions);
  }
  if (!s.ok()) return s;
  return w.Commit();
}

Result<TokensFile> ReadTokensFile(const std::string& path) {
  auto reader = tokenizer::Hdf5Reader::Open(path);
  if (!reader.ok()) return reader.status();
  const tokenizer::Hdf5Reader& r = **reader;
  auto format = r.ReadString("", "format");
  if (!format.ok() || *format != "anyrig-tokens") {
    return Status::Error(path + ": not an anyrig tokens file" +
                         (format.ok() ? " (format '" + EscapeForMessage(*format) + "')"
                                      : " (no 'format' attribute)"));
  }
  auto version = r.ReadInt("", "format_version");
  if (!version.ok()) return version.status();
  if (*version != kTokensFormatVersion) {
    return Status::Error(path + ": tokens format_version " + std::to_string(*version) +
                         ", this build reads " + std::to_string(kTokensFormatVersion));
  }
  TokensFile file;
  auto hash = r.ReadString("", "model_hash");
  auto layers = r.ReadInt("", "layers");
  auto codes = r.ReadInt("", "codebook_size");
  auto ds = r.ReadInt("", "downsample");
  auto fps = r.ReadDouble("", "model_fps");
  for (const Status* st : {&hash.status(), &layers.status(), &codes.status(), &ds.status(), &fps.status()}) {
    if (!st->ok()) return *st;
  }
  // Bounds far beyond any model, so a hostile file cannot make the readers allocate much.
  if (*layers < 1 || *layers > 64 || *codes < 1 || *codes > (1 << 20) || *ds < 1 || *ds > 64 ||
      !(std::isfinite(*fps) && *fps > 0 && *fps <= 10000)) {
    std::ostringstream msg;
    msg << path << ": implausible token format: layers " << *layers << ", codebook_size " << *codes
        << ", downsample " << *ds << ", model_fps " << *fps;
    return Status::Error(msg.str());
  }
  file.model_hash = *hash;
  file.layers = static_cast<int>(*layers);
  file.codebook_size = static_cast<int>(*codes);
  file.downsample = static_cast<int>(*ds);
  file.model_fps = *fps;
  for (const std::string& name : r.Children("clips")) {
    const std::string g = "clips/" + name;
    TokenClip c;
    c.name = name;
    const std::string clip = "clip '" + EscapeForMessage(name) + "'";
    auto tokens = r.ReadTensor(g + "/tokens");
    if (!tokens.ok()) return tokens.status();
    if (tokens->scalar_type() != torch::kInt || tokens->dim() != 2 ||
        tokens->size(1) != file.layers) {
      std::ostringstream msg;
      msg << path << ": " << clip << ": tokens must be int32 [T', " << file.layers
          << "], found " << tokens->sizes();
      return Status::Error(msg.str());
    }
    if (tokens->numel() > 0) {
      const torch::Tensor bad = (*tokens < 0).logical_or(*tokens >= file.codebook_size).nonzero();
      if (bad.size(0) > 0) {
        const int64_t row = bad[0][0].item<int64_t>(), layer = bad[0][1].item<int64_t>();
        std::ostringstream msg;
        msg << path << ": " << clip << ": token " << (*tokens)[row][layer].item<int>() << " at row "
            << row << ", layer " << layer << " is outside the codebook of " << file.codebook_size
            << " codes";
        return Status::Error(msg.str());
      }
    }
    c.tokens = *tokens;
    auto source = r.ReadString(g, "source");
    auto cfps = r.ReadDouble(g, "fps");
    auto frames = r.ReadInt(g, "frames");
    auto mframes = r.ReadInt(g, "model_frames");
    auto rig = r.ReadString(g, "rig_hash");
    for (const Status* st : {&source.status(), &cfps.status(), &frames.status(), &mframes.status(), &rig.status()}) {
      if (!st->ok()) return Status::Error(st->message() + " (" + clip + ")");
    }
    if (!(std::isfinite(*cfps) && *cfps > 0) || *frames < 0 || *mframes < 0) {
      std::ostringstream msg;
      msg << path << ": " << clip << ": fps " << *cfps << ", frames " << *frames
          << ", model_frames " << *mframes << " (fps must be positive, frames not negative)";
      return Status::Error(msg.str());
    }
    c.source = *source;
    c.fps = *cfps;
    c.frames = *frames;
    c.model_frames = *mframes;
    c.rig_hash = *rig;
    auto captions = r.ReadString(g, "captions");
    if (captions.ok() && !captions->empty()) {
      std::istringstream in(*captions);
      std::string line;
      while (std::getline(in, line)) c.captions.push_back(line);
    }
    file.clips.push_back(std::move(c));
  }
  return file;
}

}  // namespace anyrig::pipeline
