// Small HDF5 layer for the project's own files (models, checkpoints, feature caches, token
// files): tensors by path ("network/encoder_blocks/0/norm0/weight"), string and integer
// attributes on the root or on a group. Writing goes to a temporary file renamed on Commit(),
// so a crash never leaves half a file; reading names the file and the dataset in every error.
//
// Integrity: every file starts with a 512-byte HDF5 user block (which HDF5 itself skips, so
// h5py and h5dump read the files as usual) holding the file's length and a digest of the rest.
// The reader checks both before libhdf5 sees a byte: libhdf5 1.10 is not memory-safe on
// damaged files (fuzzing found a use-after-free in H5O__attr_exists), so a truncated, bit-
// flipped or foreign file must be refused here, with a message that says which.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "skeleton/status.h"

namespace anyrig::tokenizer {

Status UpgradeLegacyFile(const std::string& from, const std::string& to);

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
  friend Status UpgradeLegacyFile(const std::string& from, const std::string& to);
  std::string path_, temp_;
  int64_t file_ = -1, lcpl_ = -1;
  bool committed_ = false;
};

class Hdf5Reader {
 public:
  // Refuses (naming the file and the reason) what Hdf5Writer did not write whole: a missing,
  // non-HDF5, truncated or altered file, or an HDF5 file without the integrity header.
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

// Rewrites an HDF5 file of an older anyrig (no integrity header) as a current one: every
// object and attribute copied by libhdf5. Only for files one trusts: they reach libhdf5
// unchecked. `anyrig model upgrade` runs it.
// (declared above: Status UpgradeLegacyFile(const std::string& from, const std::string& to))

// Short hex digest (FNV-1a 64) of bytes: model and rig hashes in token files.
std::string HexDigest(const void* data, size_t size, uint64_t seed = 14695981039346656037ULL);

}  // namespace anyrig::tokenizer
