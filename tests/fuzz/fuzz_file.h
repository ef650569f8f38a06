// The fuzz input as a file, for readers that take a path (HDF5 opens files, not buffers):
// written once per input to a per-process path in /dev/shm (or $TMPDIR), removed afterwards.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace anyrig::fuzz {

class InputFile {
 public:
  InputFile(const uint8_t* data, size_t size, const char* suffix) {
    const char* dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : std::getenv("TMPDIR");
    path_ = std::string(dir ? dir : "/tmp") + "/anyrig_fuzz_" + std::to_string(getpid()) + suffix;
    FILE* f = std::fopen(path_.c_str(), "wb");
    if (!f) return;
    ok_ = std::fwrite(data, 1, size, f) == size;
    ok_ = (std::fclose(f) == 0) && ok_;
  }
  ~InputFile() { std::remove(path_.c_str()); }
  bool ok() const { return ok_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  bool ok_ = false;
};

}  // namespace anyrig::fuzz
