// The text encoder's weight file: one HDF5 file holding every float32 tensor by name, the
// SentencePiece model (serialised ModelProto) and a format version. Loading is strict: a
// missing, extra or mis-shaped tensor is an error that names it (DESIGN.md section 7).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "skeleton/status.h"

namespace anyrig::text {

// A float32 array in row-major order; values.size() is the product of shape.
struct FloatArray {
  std::vector<int64_t> shape;
  std::vector<float> values;
};

struct WeightFile {
  int format_version = 0;
  std::map<std::string, std::string> attributes;  // provenance text; written, not read back
  std::map<std::string, FloatArray> arrays;       // "layer0/qkv/weight" -> [256, 768]
  std::string tokenizer_model;                    // serialised SentencePiece ModelProto
};

// Writes `path` through a temporary file and a rename, so a crash never leaves half a file.
Status WriteWeightFile(const std::string& path, const WeightFile& file);

// Reads `path`; the file must have `format_version`, exactly the arrays named in `expected`
// with exactly those shapes, and a tokenizer model.
Result<WeightFile> ReadWeightFile(const std::string& path, int format_version,
                                  const std::map<std::string, std::vector<int64_t>>& expected);

}  // namespace anyrig::text

namespace anyrig::text {

// Writes sentence embeddings to HDF5: dataset "embeddings" float32 [N, dim] and "sentences"
// (variable-length UTF-8 strings, N), through a temporary file and a rename.
Status WriteEmbeddingFile(const std::string& path, const std::vector<std::string>& sentences,
                          const std::vector<float>& embeddings, int dim);

}  // namespace anyrig::text
