// Token files (DESIGN.md section 7): HDF5, one group per clip under clips/, each with
// `tokens` int32 [T', layers] and the attributes source file, fps, frames, model_frames, rig
// hash and model hash; the root names the format, its version and the model.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "skeleton/status.h"

namespace anyrig::pipeline {

constexpr int kTokensFormatVersion = 1;

struct TokenClip {
  std::string name;          // group name (the source path with '/' as '|')
  std::string source;        // source file
  double fps = 0;            // the source clip's frame rate
  int64_t frames = 0;        // the source clip's frames
  int64_t model_frames = 0;  // frames at the model's fps the tokens stand for
  std::string rig_hash;
  std::vector<std::string> captions;
  torch::Tensor tokens;      // [T', layers] int32
};

struct TokensFile {
  std::string model_hash;
  int layers = 0, codebook_size = 0, downsample = 0;
  double model_fps = 0;
  std::vector<TokenClip> clips;
};

// Group name for a source path: '/' becomes '|', so nested paths stay one group level.
std::string TokenGroupName(const std::string& source);

Status WriteTokensFile(const std::string& path, const TokensFile& file);
// Strict: format, version, every attribute and a tokens dataset of the right type and width;
// errors name the file and the clip.
Result<TokensFile> ReadTokensFile(const std::string& path);

}  // namespace anyrig::pipeline
