// The integrity header of every HDF5 file anyrig writes: the file's first 512 bytes are an
// HDF5 user block (libhdf5, h5py and h5dump skip it) holding
//   "anyrig-h5 1\nbytes N\ndigest HEX\n", zero-padded,
// with N the file's length and HEX a 64-bit digest of the bytes after the block. Readers check
// it before libhdf5 sees a byte: libhdf5 1.10 itself reads freed memory on some damaged
// files (tests/fuzz/regressions/tokens/hdf5_use_after_free.h5), so none may reach it.
// Byte-level only: the writers create the file with H5Pset_userblock(kIntegrityHeaderBytes).
#pragma once

#include <string>

namespace anyrig {

constexpr int kIntegrityHeaderBytes = 512;

// Writes the header into the reserved user block of the closed file `path`.
bool SealIntegrityHeader(const std::string& path);

struct IntegrityCheck {
  enum class Kind { kIntact, kPlainHdf5, kForeign, kDamaged, kUnreadable };
  Kind kind = Kind::kIntact;
  // What is wrong, for a message after the path: "truncated: N of the M bytes written",
  // "damaged: ...", "not an HDF5 file written by anyrig", "an HDF5 file without anyrig's
  // integrity header" (kPlainHdf5: callers add how to convert), "cannot be opened".
  std::string problem;
  bool ok() const { return kind == Kind::kIntact; }
};
IntegrityCheck CheckIntegrityHeader(const std::string& path);

}  // namespace anyrig
