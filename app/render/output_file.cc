#include "app/render/output_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

namespace anyrig::render {

std::string TemporaryPathFor(const std::string& path) {
  return path + "." + std::to_string(::getpid()) + ".tmp";
}

Status CommitTemporary(const std::string& temporary, const std::string& path) {
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(temporary.c_str());
    return Status::Error(path + ": cannot write (" + why + ")");
  }
  return Status::Ok();
}

Status WriteFileAtomically(const std::string& path, const std::string& data) {
  const std::string temporary = TemporaryPathFor(path);
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) return Status::Error(path + ": cannot create (" + std::strerror(errno) + ")");
    out.write(data.data(), static_cast<std::streamsize>(data.size()));
    out.close();
    if (!out) {
      std::remove(temporary.c_str());
      return Status::Error(path + ": write failed");
    }
  }
  return CommitTemporary(temporary, path);
}

}  // namespace anyrig::render
