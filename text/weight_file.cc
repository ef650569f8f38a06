#include "text/weight_file.h"

#include <hdf5.h>
#include <unistd.h>

#include <cstdio>
#include <functional>
#include <set>
#include <sstream>

#include "skeleton/integrity_header.h"

namespace anyrig::text {
namespace {

// Seals the closed, completely written temporary file (skeleton/integrity_header.h) and moves
// it over `path` (removing it on failure).
Status RenameIntoPlace(const std::string& temp, const std::string& path) {
  if (!SealIntegrityHeader(temp)) {
    std::remove(temp.c_str());
    return Status::Error(path + ": cannot write the integrity header of " + temp);
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    std::remove(temp.c_str());
    return Status::Error(path + ": cannot rename " + temp + " into place");
  }
  return Status::Ok();
}

constexpr char kTokenizerDataset[] = "tokenizer/sentencepiece_model";
constexpr char kVersionAttribute[] = "format_version";

std::string ShapeText(const std::vector<int64_t>& shape) {
  std::ostringstream out;
  out << "[";
  for (size_t i = 0; i < shape.size(); ++i) out << (i ? ", " : "") << shape[i];
  out << "]";
  return out.str();
}

// Closes an HDF5 handle when it goes out of scope.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

// File-creation properties with the user block the integrity header lives in.
hid_t UserBlockProperties() {
  const hid_t fcpl = H5Pcreate(H5P_FILE_CREATE);
  H5Pset_userblock(fcpl, kIntegrityHeaderBytes);
  return fcpl;
}

// HDF5 prints its error stack to stderr by default; we report our own messages instead.
void SilenceHdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

bool WriteStringAttribute(hid_t object, const std::string& name, const std::string& value) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), value.empty() ? 1 : value.size());
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attribute(
      H5Acreate2(object, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
      H5Aclose);
  if (!attribute.ok()) return false;
  const std::string stored = value.empty() ? std::string(1, '\0') : value;
  return H5Awrite(attribute.get(), type.get(), stored.data()) >= 0;
}

bool WriteDataset(hid_t file, hid_t lcpl, const std::string& name, hid_t type,
                  const std::vector<hsize_t>& dims, const void* data) {
  Handle space(dims.empty() ? H5Screate(H5S_SCALAR)
                            : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
               H5Sclose);
  Handle dataset(H5Dcreate2(file, name.c_str(), type, space.get(), lcpl, H5P_DEFAULT, H5P_DEFAULT),
                 H5Dclose);
  if (!dataset.ok()) return false;
  return H5Dwrite(dataset.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0;
}

// Names of every dataset in the file, "group/sub/name".
std::set<std::string> DatasetNames(hid_t file) {
  std::set<std::string> names;
  auto visit = [](hid_t, const char* name, const H5O_info_t* info, void* data) -> herr_t {
    if (info->type == H5O_TYPE_DATASET) static_cast<std::set<std::string>*>(data)->insert(name);
    return 0;
  };
  H5Ovisit(file, H5_INDEX_NAME, H5_ITER_NATIVE, visit, &names);
  return names;
}

Result<std::vector<int64_t>> DatasetShape(hid_t dataset) {
  Handle space(H5Dget_space(dataset), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) return Status::Error("unreadable dataspace");
  std::vector<hsize_t> dims(rank);
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  return std::vector<int64_t>(dims.begin(), dims.end());
}

}  // namespace

Status WriteWeightFile(const std::string& path, const WeightFile& file) {
  SilenceHdf5();
  const std::string temp = path + ".tmp" + std::to_string(getpid());
  {
    Handle fcpl(UserBlockProperties(), H5Pclose);
    Handle h5(H5Fcreate(temp.c_str(), H5F_ACC_TRUNC, fcpl.get(), H5P_DEFAULT), H5Fclose);
    if (!h5.ok()) return Status::Error(path + ": cannot create " + temp);
    Handle lcpl(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
    H5Pset_create_intermediate_group(lcpl.get(), 1);
    bool ok = true;
    {
      Handle space(H5Screate(H5S_SCALAR), H5Sclose);
      Handle attribute(H5Acreate2(h5.get(), kVersionAttribute, H5T_NATIVE_INT, space.get(),
                                  H5P_DEFAULT, H5P_DEFAULT),
                       H5Aclose);
      ok = attribute.ok() && H5Awrite(attribute.get(), H5T_NATIVE_INT, &file.format_version) >= 0;
    }
    for (const auto& [name, value] : file.attributes) {
      ok = ok && WriteStringAttribute(h5.get(), name, value);
    }
    for (const auto& [name, array] : file.arrays) {
      int64_t count = 1;
      for (int64_t d : array.shape) count *= d;
      if (count != static_cast<int64_t>(array.values.size())) {
        std::remove(temp.c_str());
        return Status::Error(path + ": tensor '" + name + "' has " +
                             std::to_string(array.values.size()) + " values for shape " +
                             ShapeText(array.shape));
      }
      const std::vector<hsize_t> dims(array.shape.begin(), array.shape.end());
      ok = ok &&
           WriteDataset(h5.get(), lcpl.get(), name, H5T_NATIVE_FLOAT, dims, array.values.data());
    }
    const std::vector<hsize_t> bytes = {file.tokenizer_model.size()};
    ok = ok && WriteDataset(h5.get(), lcpl.get(), kTokenizerDataset, H5T_NATIVE_UINT8, bytes,
                            file.tokenizer_model.data());
    ok = ok && H5Fflush(h5.get(), H5F_SCOPE_GLOBAL) >= 0;
    if (!ok) {
      std::remove(temp.c_str());
      return Status::Error(path + ": writing " + temp + " failed");
    }
  }
  return RenameIntoPlace(temp, path);
}

Result<WeightFile> ReadWeightFile(const std::string& path, int format_version,
                                  const std::map<std::string, std::vector<int64_t>>& expected) {
  SilenceHdf5();
  if (access(path.c_str(), R_OK) != 0) return Status::Error(path + ": no such readable file");
  const IntegrityCheck integrity = CheckIntegrityHeader(path);
  if (!integrity.ok()) {
    return Status::Error(path + ": " + integrity.problem +
                         (integrity.kind == IntegrityCheck::Kind::kPlainHdf5
                              ? " (made by an earlier anyrig: scripts/prepare-text-encoder.sh "
                                "converts it again)"
                              : ""));
  }
  Handle h5(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!h5.ok()) return Status::Error(path + ": not an HDF5 file");
  WeightFile file;
  {
    if (H5Aexists(h5.get(), kVersionAttribute) <= 0) {
      return Status::Error(path + ": attribute '" + kVersionAttribute + "' missing");
    }
    Handle attribute(H5Aopen(h5.get(), kVersionAttribute, H5P_DEFAULT), H5Aclose);
    if (H5Aread(attribute.get(), H5T_NATIVE_INT, &file.format_version) < 0) {
      return Status::Error(path + ": attribute '" + kVersionAttribute + "' unreadable");
    }
    if (file.format_version != format_version) {
      return Status::Error(path + ": format_version " + std::to_string(file.format_version) +
                           ", this build reads " + std::to_string(format_version) +
                           " (rerun scripts/prepare-text-encoder.sh)");
    }
  }
  std::set<std::string> present = DatasetNames(h5.get());
  for (const auto& [name, shape] : expected) {
    if (!present.count(name)) return Status::Error(path + ": tensor '" + name + "' missing");
    Handle dataset(H5Dopen2(h5.get(), name.c_str(), H5P_DEFAULT), H5Dclose);
    auto found = DatasetShape(dataset.get());
    if (!found.ok() || *found != shape) {
      return Status::Error(path + ": tensor '" + name + "' has shape " +
                           (found.ok() ? ShapeText(*found) : "?") + ", expected " +
                           ShapeText(shape));
    }
    FloatArray array;
    array.shape = shape;
    int64_t count = 1;
    for (int64_t d : shape) count *= d;
    array.values.resize(count);
    if (H5Dread(dataset.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                array.values.data()) < 0) {
      return Status::Error(path + ": tensor '" + name + "' unreadable as float32");
    }
    file.arrays.emplace(name, std::move(array));
    present.erase(name);
  }
  if (!present.count(kTokenizerDataset)) {
    return Status::Error(path + ": tensor '" + kTokenizerDataset + "' missing");
  }
  {
    Handle dataset(H5Dopen2(h5.get(), kTokenizerDataset, H5P_DEFAULT), H5Dclose);
    auto shape = DatasetShape(dataset.get());
    if (!shape.ok() || shape->size() != 1) {
      return Status::Error(path + ": tensor '" + kTokenizerDataset + "' must be 1-D bytes");
    }
    file.tokenizer_model.resize((*shape)[0]);
    if (H5Dread(dataset.get(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                file.tokenizer_model.data()) < 0) {
      return Status::Error(path + ": tensor '" + kTokenizerDataset + "' unreadable");
    }
    present.erase(kTokenizerDataset);
  }
  if (!present.empty()) {
    return Status::Error(path + ": unexpected tensor '" + *present.begin() + "'");
  }
  return file;
}

Status WriteEmbeddingFile(const std::string& path, const std::vector<std::string>& sentences,
                          const std::vector<float>& embeddings, int dim) {
  SilenceHdf5();
  if (embeddings.size() != sentences.size() * static_cast<size_t>(dim)) {
    return Status::Error(path + ": " + std::to_string(embeddings.size()) + " values for " +
                         std::to_string(sentences.size()) + " sentences of " + std::to_string(dim));
  }
  const std::string temp = path + ".tmp" + std::to_string(getpid());
  {
    Handle fcpl(UserBlockProperties(), H5Pclose);
    Handle h5(H5Fcreate(temp.c_str(), H5F_ACC_TRUNC, fcpl.get(), H5P_DEFAULT), H5Fclose);
    if (!h5.ok()) return Status::Error(path + ": cannot create " + temp);
    const std::vector<hsize_t> dims = {sentences.size(), static_cast<hsize_t>(dim)};
    bool ok = WriteDataset(h5.get(), H5P_DEFAULT, "embeddings", H5T_NATIVE_FLOAT, dims,
                           embeddings.data());
    Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(type.get(), H5T_VARIABLE);
    H5Tset_cset(type.get(), H5T_CSET_UTF8);
    std::vector<const char*> pointers;
    for (const std::string& s : sentences) pointers.push_back(s.c_str());
    const std::vector<hsize_t> count = {sentences.size()};
    ok = ok && WriteDataset(h5.get(), H5P_DEFAULT, "sentences", type.get(), count, pointers.data());
    ok = ok && H5Fflush(h5.get(), H5F_SCOPE_GLOBAL) >= 0;
    if (!ok) {
      std::remove(temp.c_str());
      return Status::Error(path + ": writing " + temp + " failed");
    }
  }
  return RenameIntoPlace(temp, path);
}

}  // namespace anyrig::text
