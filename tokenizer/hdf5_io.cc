#include "tokenizer/hdf5_io.h"

#include <hdf5.h>
#include <dirent.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <vector>

#include "skeleton/escape.h"
#include "skeleton/integrity_header.h"

namespace anyrig::tokenizer {
namespace {

void Silence() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

// libhdf5 must not see a damaged file (skeleton/integrity_header.h); the advice for a file of
// anyrig 0.1, written before the header existed.
std::string CheckIntegrity(const std::string& path) {
  const IntegrityCheck c = CheckIntegrityHeader(path);
  if (c.kind == IntegrityCheck::Kind::kPlainHdf5) {
    return c.problem + " (written by another program, or by anyrig before version 0.2: "
           "`anyrig model upgrade OLD -o NEW` converts it)";
  }
  return c.problem;
}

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

hid_t HalfType() {
  static hid_t type = [] {
    hid_t t = H5Tcopy(H5T_IEEE_F32LE);
    H5Tset_fields(t, 15, 10, 5, 0, 10);
    H5Tset_size(t, 2);
    H5Tset_ebias(t, 15);
    return t;
  }();
  return type;
}

// Opens `object` ("" = root) as a group or dataset.
hid_t OpenObject(hid_t file, const std::string& object) {
  return H5Oopen(file, object.empty() ? "/" : object.c_str(), H5P_DEFAULT);
}

// PATH.tmpPID files of writers that were killed (their process is gone): removed, so an
// interrupted run leaves nothing behind once the next write of the same file starts.
void RemoveStaleTemporaries(const std::string& path) {
  const size_t slash = path.rfind('/');
  const std::string folder = slash == std::string::npos ? "." : path.substr(0, slash);
  const std::string prefix = (slash == std::string::npos ? path : path.substr(slash + 1)) + ".tmp";
  DIR* dir = opendir(folder.c_str());
  if (dir == nullptr) return;
  while (dirent* e = readdir(dir)) {
    const std::string name = e->d_name;
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string pid = name.substr(prefix.size());
    if (pid.find_first_not_of("0123456789") != std::string::npos || pid.size() > 9) continue;
    if (kill(static_cast<pid_t>(std::stol(pid)), 0) != 0 && errno == ESRCH) {
      std::remove((folder + "/" + name).c_str());
    }
  }
  closedir(dir);
}

}  // namespace

Result<std::unique_ptr<Hdf5Writer>> Hdf5Writer::Create(const std::string& path) {
  Silence();
  RemoveStaleTemporaries(path);
  std::unique_ptr<Hdf5Writer> w(new Hdf5Writer());
  w->path_ = path;
  w->temp_ = path + ".tmp" + std::to_string(getpid());
  Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
  H5Pset_userblock(fcpl.get(), kIntegrityHeaderBytes);
  w->file_ = H5Fcreate(w->temp_.c_str(), H5F_ACC_TRUNC, fcpl.get(), H5P_DEFAULT);
  if (w->file_ < 0) return Status::Error(path + ": cannot create " + w->temp_);
  w->lcpl_ = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(w->lcpl_, 1);
  return w;
}

Hdf5Writer::~Hdf5Writer() {
  if (lcpl_ >= 0) H5Pclose(lcpl_);
  if (file_ >= 0) H5Fclose(file_);
  if (!committed_ && !temp_.empty()) std::remove(temp_.c_str());
}

Status Hdf5Writer::EnsureGroup(const std::string& group) {
  if (group.empty() || H5Lexists(file_, group.c_str(), H5P_DEFAULT) > 0) return Status::Ok();
  Handle g(H5Gcreate2(file_, group.c_str(), lcpl_, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  if (!g.ok()) return Status::Error(path_ + ": cannot create group '" + group + "'");
  return Status::Ok();
}

Status Hdf5Writer::WriteTensor(const std::string& name, const torch::Tensor& tensor) {
  const torch::Tensor t = tensor.detach().contiguous();
  hid_t type;
  switch (t.scalar_type()) {
    case torch::kFloat: type = H5T_NATIVE_FLOAT; break;
    case torch::kHalf: type = HalfType(); break;
    case torch::kInt: type = H5T_NATIVE_INT32; break;
    case torch::kLong: type = H5T_NATIVE_INT64; break;
    case torch::kByte: type = H5T_NATIVE_UINT8; break;
    case torch::kBool: return WriteTensor(name, t.to(torch::kByte));
    case torch::kDouble: type = H5T_NATIVE_DOUBLE; break;
    default:
      return Status::Error(path_ + ": tensor '" + EscapeForMessage(name, 200) + "' has an unsupported type");
  }
  std::vector<hsize_t> dims(t.sizes().begin(), t.sizes().end());
  Handle space(dims.empty() ? H5Screate(H5S_SCALAR)
                            : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
               H5Sclose);
  Handle dataset(H5Dcreate2(file_, name.c_str(), type, space.get(), lcpl_, H5P_DEFAULT, H5P_DEFAULT),
                 H5Dclose);
  if (!dataset.ok() ||
      (t.numel() > 0 && H5Dwrite(dataset.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, t.data_ptr()) < 0)) {
    return Status::Error(path_ + ": cannot write tensor '" + EscapeForMessage(name, 200) + "'");
  }
  return Status::Ok();
}

Status Hdf5Writer::WriteString(const std::string& object, const std::string& name,
                               const std::string& value) {
  Status g = EnsureGroup(object);
  if (!g.ok()) return g;
  Handle obj(OpenObject(file_, object), H5Oclose);
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), value.empty() ? 1 : value.size());
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  H5Tset_cset(type.get(), H5T_CSET_UTF8);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(obj.get(), name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose);
  const std::string stored = value.empty() ? std::string(1, '\0') : value;
  if (!attr.ok() || H5Awrite(attr.get(), type.get(), stored.data()) < 0) {
    return Status::Error(path_ + ": cannot write attribute '" + EscapeForMessage(name, 200) + "'");
  }
  return Status::Ok();
}

Status Hdf5Writer::WriteInt(const std::string& object, const std::string& name, int64_t value) {
  Status g = EnsureGroup(object);
  if (!g.ok()) return g;
  Handle obj(OpenObject(file_, object), H5Oclose);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(obj.get(), name.c_str(), H5T_NATIVE_INT64, space.get(), H5P_DEFAULT,
                         H5P_DEFAULT),
              H5Aclose);
  if (!attr.ok() || H5Awrite(attr.get(), H5T_NATIVE_INT64, &value) < 0) {
    return Status::Error(path_ + ": cannot write attribute '" + EscapeForMessage(name, 200) + "'");
  }
  return Status::Ok();
}

Status Hdf5Writer::WriteDouble(const std::string& object, const std::string& name, double value) {
  Status g = EnsureGroup(object);
  if (!g.ok()) return g;
  Handle obj(OpenObject(file_, object), H5Oclose);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(obj.get(), name.c_str(), H5T_NATIVE_DOUBLE, space.get(), H5P_DEFAULT,
                         H5P_DEFAULT),
              H5Aclose);
  if (!attr.ok() || H5Awrite(attr.get(), H5T_NATIVE_DOUBLE, &value) < 0) {
    return Status::Error(path_ + ": cannot write attribute '" + EscapeForMessage(name, 200) + "'");
  }
  return Status::Ok();
}

Status Hdf5Writer::Commit() {
  if (H5Fflush(file_, H5F_SCOPE_GLOBAL) < 0) return Status::Error(path_ + ": flush failed");
  H5Pclose(lcpl_);
  lcpl_ = -1;
  if (H5Fclose(file_) < 0) {
    file_ = -1;
    return Status::Error(path_ + ": closing " + temp_ + " failed");
  }
  file_ = -1;
  if (!SealIntegrityHeader(temp_)) return Status::Error(path_ + ": cannot write the header of " + temp_);
  if (std::rename(temp_.c_str(), path_.c_str()) != 0) {
    return Status::Error(path_ + ": cannot rename " + temp_ + " into place");
  }
  committed_ = true;
  return Status::Ok();
}

Result<std::unique_ptr<Hdf5Reader>> Hdf5Reader::Open(const std::string& path) {
  Silence();
  if (access(path.c_str(), R_OK) != 0) return Status::Error(path + ": no such readable file");
  const std::string problem = CheckIntegrity(path);
  if (!problem.empty()) return Status::Error(path + ": " + problem);
  if (H5Fis_hdf5(path.c_str()) <= 0) return Status::Error(path + ": not an HDF5 file");
  std::unique_ptr<Hdf5Reader> r(new Hdf5Reader());
  r->path_ = path;
  r->file_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (r->file_ < 0) return Status::Error(path + ": cannot open as HDF5 (damaged or truncated?)");
  return r;
}

Hdf5Reader::~Hdf5Reader() {
  if (file_ >= 0) H5Fclose(file_);
}

bool Hdf5Reader::HasObject(const std::string& name) const {
  if (name.empty()) return true;
  // every prefix must exist for H5Lexists to answer without error
  size_t pos = 0;
  while ((pos = name.find('/', pos + 1)) != std::string::npos) {
    if (H5Lexists(file_, name.substr(0, pos).c_str(), H5P_DEFAULT) <= 0) return false;
  }
  return H5Lexists(file_, name.c_str(), H5P_DEFAULT) > 0;
}

bool Hdf5Reader::HasDataset(const std::string& name) const {
  if (!HasObject(name)) return false;
  H5O_info_t info;
  if (H5Oget_info_by_name(file_, name.c_str(), &info, H5P_DEFAULT) < 0) return false;
  return info.type == H5O_TYPE_DATASET;
}

std::vector<std::string> Hdf5Reader::Datasets(const std::string& group) const {
  std::vector<std::string> names;
  if (!HasObject(group)) return names;
  Handle g(OpenObject(file_, group), H5Oclose);
  auto visit = [](hid_t, const char* name, const H5O_info_t* info, void* data) -> herr_t {
    if (info->type == H5O_TYPE_DATASET) static_cast<std::vector<std::string>*>(data)->push_back(name);
    return 0;
  };
  H5Ovisit(g.get(), H5_INDEX_NAME, H5_ITER_NATIVE, visit, &names);
  if (!group.empty()) {
    for (std::string& n : names) n = group + "/" + n;
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<std::string> Hdf5Reader::Children(const std::string& group) const {
  std::vector<std::string> names;
  if (!HasObject(group)) return names;
  Handle g(H5Gopen2(file_, group.empty() ? "/" : group.c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.ok()) return names;
  auto visit = [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
    static_cast<std::vector<std::string>*>(data)->push_back(name);
    return 0;
  };
  H5Literate(g.get(), H5_INDEX_NAME, H5_ITER_NATIVE, nullptr, visit, &names);
  std::sort(names.begin(), names.end());
  return names;
}

Result<torch::Tensor> Hdf5Reader::ReadTensor(const std::string& name) const {
  if (!HasDataset(name)) return Status::Error(path_ + ": dataset '" + EscapeForMessage(name, 200) + "' missing");
  Handle dataset(H5Dopen2(file_, name.c_str(), H5P_DEFAULT), H5Dclose);
  Handle space(H5Dget_space(dataset.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0 || rank > 8) return Status::Error(path_ + ": dataset '" + EscapeForMessage(name, 200) + "': bad rank");
  std::vector<hsize_t> dims(rank);
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  std::vector<int64_t> shape(dims.begin(), dims.end());
  Handle type(H5Dget_type(dataset.get()), H5Tclose);
  const H5T_class_t cls = H5Tget_class(type.get());
  const size_t size = H5Tget_size(type.get());
  torch::ScalarType st;
  hid_t mem;
  if (cls == H5T_FLOAT && size == 4) {
    st = torch::kFloat, mem = H5T_NATIVE_FLOAT;
  } else if (cls == H5T_FLOAT && size == 8) {
    st = torch::kDouble, mem = H5T_NATIVE_DOUBLE;
  } else if (cls == H5T_FLOAT && size == 2) {
    st = torch::kHalf, mem = HalfType();
  } else if (cls == H5T_INTEGER && size == 4) {
    st = torch::kInt, mem = H5T_NATIVE_INT32;
  } else if (cls == H5T_INTEGER && size == 8) {
    st = torch::kLong, mem = H5T_NATIVE_INT64;
  } else if (cls == H5T_INTEGER && size == 1) {
    st = torch::kByte, mem = H5T_NATIVE_UINT8;
  } else {
    return Status::Error(path_ + ": dataset '" + EscapeForMessage(name, 200) + "' has an unsupported type");
  }
  int64_t count = 1;
  bool too_large = false;
  for (hsize_t d : dims) {  // checked: a damaged file may claim any extent
    too_large = too_large || d > (hsize_t{1} << 31) || (d > 0 && count > (int64_t{1} << 31) / static_cast<int64_t>(d));
    if (!too_large) count *= static_cast<int64_t>(d);
  }
  if (too_large || count > (int64_t{1} << 31)) {
    return Status::Error(path_ + ": dataset '" + EscapeForMessage(name, 200) + "' is too large");
  }
  torch::Tensor t = torch::empty(shape, torch::TensorOptions().dtype(st));
  if (count > 0 && H5Dread(dataset.get(), mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, t.data_ptr()) < 0) {
    return Status::Error(path_ + ": dataset '" + EscapeForMessage(name, 200) + "' unreadable");
  }
  return t;
}

Result<std::string> Hdf5Reader::ReadString(const std::string& object, const std::string& name) const {
  if (!HasObject(object) || H5Aexists_by_name(file_, object.empty() ? "/" : object.c_str(),
                                              name.c_str(), H5P_DEFAULT) <= 0) {
    return Status::Error(path_ + ": attribute '" + EscapeForMessage(name, 200) + "' missing" +
                         (object.empty() ? "" : " on '" + object + "'"));
  }
  Handle attr(H5Aopen_by_name(file_, object.empty() ? "/" : object.c_str(), name.c_str(),
                              H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) > 0) {
    return Status::Error(path_ + ": attribute '" + EscapeForMessage(name, 200) + "' is not a fixed-length string");
  }
  const size_t size = H5Tget_size(type.get());
  if (size > (size_t{256} << 20)) {
    return Status::Error(path_ + ": attribute '" + EscapeForMessage(name, 200) + "' is too large");
  }
  std::string value(size, '\0');
  if (H5Aread(attr.get(), type.get(), value.data()) < 0) {
    return Status::Error(path_ + ": attribute '" + EscapeForMessage(name, 200) + "' unreadable");
  }
  while (!value.empty() && value.back() == '\0') value.pop_back();
  return value;
}

Result<int64_t> Hdf5Reader::ReadInt(const std::string& object, const std::string& name) const {
  if (!HasObject(object) || H5Aexists_by_name(file_, object.empty() ? "/" : object.c_str(),
                                              name.c_str(), H5P_DEFAULT) <= 0) {
    return Status::Error(path_ + ": attribute '" + EscapeForMessage(name, 200) + "' missing");
  }
  Handle attr(H5Aopen_by_name(file_, object.empty() ? "/" : object.c_str(), name.c_str(),
                              H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_INTEGER) {
    return Status::Error(path_ + ": attribute '" + EscapeForMessage(name, 200) + "' is not an integer");
  }
  int64_t value = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_INT64, &value) < 0) {
    return Status::Error(path_ + ": attribute '" + EscapeForMessage(name, 200) + "' unreadable");
  }
  return value;
}

Result<double> Hdf5Reader::ReadDouble(const std::string& object, const std::string& name) const {
  if (!HasObject(object) || H5Aexists_by_name(file_, object.empty() ? "/" : object.c_str(),
                                              name.c_str(), H5P_DEFAULT) <= 0) {
    return Status::Error(path_ + ": attribute '" + EscapeForMessage(name, 200) + "' missing");
  }
  Handle attr(H5Aopen_by_name(file_, object.empty() ? "/" : object.c_str(), name.c_str(),
                              H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_FLOAT && H5Tget_class(type.get()) != H5T_INTEGER) {
    return Status::Error(path_ + ": attribute '" + EscapeForMessage(name, 200) + "' is not a number");
  }
  double value = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &value) < 0) {
    return Status::Error(path_ + ": attribute '" + EscapeForMessage(name, 200) + "' unreadable");
  }
  return value;
}

Status UpgradeLegacyFile(const std::string& from, const std::string& to) {
  Silence();
  if (CheckIntegrity(from).empty()) return Status::Error(from + ": already a current anyrig file");
  if (H5Fis_hdf5(from.c_str()) <= 0) return Status::Error(from + ": not an HDF5 file");
  Handle source(H5Fopen(from.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!source.ok()) return Status::Error(from + ": cannot open as HDF5 (damaged or truncated?)");
  auto writer = Hdf5Writer::Create(to);
  if (!writer.ok()) return writer.status();
  const hid_t target = (*writer)->file_;
  struct Copy {
    hid_t source, target;
    bool ok = true;
  } copy{source.get(), target};
  auto objects = [](hid_t group, const char* name, const H5L_info_t*, void* data) -> herr_t {
    auto* c = static_cast<Copy*>(data);
    c->ok = c->ok && H5Ocopy(group, name, c->target, name, H5P_DEFAULT, H5P_DEFAULT) >= 0;
    return c->ok ? 0 : -1;
  };
  H5Literate(source.get(), H5_INDEX_NAME, H5_ITER_NATIVE, nullptr, objects, &copy);
  auto attributes = [](hid_t object, const char* name, const H5A_info_t*, void* data) -> herr_t {
    auto* c = static_cast<Copy*>(data);
    Handle a(H5Aopen(object, name, H5P_DEFAULT), H5Aclose);
    Handle type(H5Aget_type(a.get()), H5Tclose);
    Handle space(H5Aget_space(a.get()), H5Sclose);
    const hssize_t n = H5Sget_simple_extent_npoints(space.get());
    std::vector<char> buffer(static_cast<size_t>(n < 0 ? 0 : n) * H5Tget_size(type.get()));
    Handle out(H5Acreate2(c->target, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    c->ok = c->ok && out.ok() && H5Aread(a.get(), type.get(), buffer.data()) >= 0 &&
            H5Awrite(out.get(), type.get(), buffer.data()) >= 0;
    return c->ok ? 0 : -1;
  };
  H5Aiterate2(source.get(), H5_INDEX_NAME, H5_ITER_NATIVE, nullptr, attributes, &copy);
  if (!copy.ok) return Status::Error(from + ": copying its objects into " + to + " failed");
  return (*writer)->Commit();
}

std::string HexDigest(const void* data, size_t size, uint64_t seed) {
  uint64_t h = seed;
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace anyrig::tokenizer
