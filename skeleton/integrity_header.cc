#include "skeleton/integrity_header.h"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

namespace anyrig {
namespace {

constexpr char kHeaderMagic[] = "anyrig-h5 1\n";
constexpr char kHdf5Signature[] = "\x89HDF\r\n\x1a\n";

// A 64-bit digest of a byte stream, mixed 8 bytes at a time (every open reads the whole file
// once for it).
class StreamDigest {
 public:
  void Update(const unsigned char* p, size_t n) {
    for (size_t i = 0; i < n; ++i) {
      word_ |= static_cast<uint64_t>(p[i]) << (8 * filled_);
      if (++filled_ == 8) Mix();
    }
  }
  std::string Hex() {
    const uint64_t length = length_ + filled_;
    if (filled_ > 0) Mix();
    word_ = length;
    Mix();
    char buf[17];
    std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h_));
    return buf;
  }

 private:
  void Mix() {
    h_ = (h_ ^ word_) * 0x9E3779B97F4A7C15ULL;
    h_ ^= h_ >> 29;
    length_ += 8;
    word_ = 0;
    filled_ = 0;
  }
  uint64_t h_ = 14695981039346656037ULL, word_ = 0, length_ = 0;
  int filled_ = 0;
};

// The digest of `file` from `offset` to its end, and that end.
bool DigestFrom(FILE* file, long offset, std::string* hex, uint64_t* size) {
  if (std::fseek(file, offset, SEEK_SET) != 0) return false;
  StreamDigest digest;
  std::vector<unsigned char> buffer(1 << 20);
  uint64_t total = offset;
  size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), file)) > 0) {
    digest.Update(buffer.data(), n);
    total += n;
  }
  if (std::ferror(file)) return false;
  *hex = digest.Hex();
  *size = total;
  return true;
}

}  // namespace

bool SealIntegrityHeader(const std::string& path) {
  FILE* f = std::fopen(path.c_str(), "r+b");
  if (f == nullptr) return false;
  std::string hex;
  uint64_t size = 0;
  bool ok = DigestFrom(f, kIntegrityHeaderBytes, &hex, &size);
  std::string header =
      std::string(kHeaderMagic) + "bytes " + std::to_string(size) + "\ndigest " + hex + "\n";
  header.resize(kIntegrityHeaderBytes, '\0');
  ok = ok && std::fseek(f, 0, SEEK_SET) == 0 &&
       std::fwrite(header.data(), 1, header.size(), f) == header.size();
  return (std::fclose(f) == 0) && ok;
}

IntegrityCheck CheckIntegrityHeader(const std::string& path) {
  using Kind = IntegrityCheck::Kind;
  IntegrityCheck c;
  FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return {Kind::kUnreadable, "cannot be opened"};
  char header[kIntegrityHeaderBytes + 1] = {};
  const size_t got = std::fread(header, 1, kIntegrityHeaderBytes, f);
  if (got < sizeof(kHeaderMagic) - 1 ||
      std::memcmp(header, kHeaderMagic, sizeof(kHeaderMagic) - 1) != 0) {
    c = got >= 8 && std::memcmp(header, kHdf5Signature, 8) == 0
            ? IntegrityCheck{Kind::kPlainHdf5, "an HDF5 file without anyrig's integrity header"}
            : IntegrityCheck{Kind::kForeign, "not an HDF5 file written by anyrig"};
  } else {
    unsigned long long bytes = 0;
    char hex[17] = {};
    if (got < static_cast<size_t>(kIntegrityHeaderBytes) ||
        std::sscanf(header + sizeof(kHeaderMagic) - 1, "bytes %llu\ndigest %16[0-9a-f]\n", &bytes,
                    hex) != 2) {
      c = {Kind::kDamaged, "damaged: its integrity header is unreadable"};
    } else {
      std::string actual;
      uint64_t size = 0;
      if (!DigestFrom(f, kIntegrityHeaderBytes, &actual, &size)) {
        c = {Kind::kUnreadable, "cannot be read"};
      } else if (size < bytes) {
        c = {Kind::kDamaged, "truncated: " + std::to_string(size) + " of the " +
                                 std::to_string(bytes) + " bytes written"};
      } else if (size > bytes) {
        c = {Kind::kDamaged, "damaged: " + std::to_string(size) + " bytes where " +
                                 std::to_string(bytes) + " were written"};
      } else if (actual != hex) {
        c = {Kind::kDamaged, "damaged: its contents do not match the digest written with them"};
      }
    }
  }
  std::fclose(f);
  return c;
}

}  // namespace anyrig
