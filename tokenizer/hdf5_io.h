// Small HDF5 layer for the project's own files (models, checkpoints, feature caches, token
// files): tensors by path ("network/encoder_blocks/0/norm0/weight"), string and integer
// attributes on the root or on a group. Writing goes to a temporary file renamed on Commit(),
// so a crash never leaves half a file; reading names the file and the dataset in every error.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "skeleton/status.h"

namespace anyrig::tokenizer {

class Hdf5Writer {
 public:
  // Creates `path`.tmp<pid>; nothing exists at `path` until Commit().
  static Result<std::unique_ptr<Hdf5Writer>> Create(const std::string& path);
  ~Hdf5Writer();  // removes the temporary file unless committed

  // float32, float16, int32, int64 and uint8 tensors keep their type; others are an error.
  Status WriteTensor(const std::string& name, const torch::Tensor& tensor);
  // `object` is "" (the root) or a group path, created when missing.
  Status WriteString(const std::string& object, const std::string& name, const std::string& value);
  Status WriteInt(const std::string& object, const std::string& name, int64_t value);
  Status WriteDouble(const std::string& object, const std::string& name, double value);
  // Flushes, closes and renames into place.
  Status Commit();

 private:
  Hdf5Writer() = default;
  Status EnsureGroup(const std::string& group);
  std::string path_, temp_;
  int64_t file_ = -1, lcpl_ = -1;
  bool committed_ = false;
};

class Hdf5Reader {
 public:
  static Result<std::unique_ptr<Hdf5Reader>> Open(const std::string& path);
  ~Hdf5Reader();

  const std::string& path() const { return path_; }
  bool HasDataset(const std::string& name) const;
  bool HasObject(const std::string& name) const;
  // Every dataset path in the file (or below `group`), sorted.
  std::vector<std::string> Datasets(const std::string& group = "") const;
  // Direct children names of a group, sorted.
  std::vector<std::string> Children(const std::string& group) const;
  // Errors name the file and dataset: missing, or not of a supported type.
  Result<torch::Tensor> ReadTensor(const std::string& name) const;
  Result<std::string> ReadString(const std::string& object, const std::string& name) const;
  Result<int64_t> ReadInt(const std::string& object, const std::string& name) const;
  Result<double> ReadDouble(const std::string& object, const std::string& name) const;

 private:
  Hdf5Reader() = default;
  std::string path_;
  int64_t file_ = -1;
};

// Short hex digest (FNV-1a 64) of bytes: model and rig hashes in token files.
std::string HexDigest(const void* data, size_t size, uint64_t seed = 14695981039346656037ULL);

}  // namespace anyrig::tokenizer
