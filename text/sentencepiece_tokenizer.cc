#include "text/sentencepiece_tokenizer.h"

#include <dlfcn.h>
#include <limits.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>

#include "text/spm_module_api.h"

namespace anyrig::text {
namespace {

constexpr char kSeparator[] = "\xe2\x96\x81";  // U+2581, SentencePiece's space

std::string ProgramDir() {
  char buffer[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", buffer, sizeof(buffer) - 1);
  if (n <= 0) return ".";
  std::string path(buffer, n);
  const size_t slash = path.rfind('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

bool IsValidUtf8(std::string_view text) {
  static const uint32_t kMinimum[] = {0, 0x80, 0x800, 0x10000};  // overlong forms are invalid
  size_t i = 0;
  while (i < text.size()) {
    const unsigned char lead = text[i];
    const int extra = lead < 0x80           ? 0
                      : (lead >> 5) == 0x6  ? 1
                      : (lead >> 4) == 0xe  ? 2
                      : (lead >> 3) == 0x1e ? 3
                                            : -1;
    if (extra < 0 || i + extra >= text.size() + (extra == 0 ? 1 : 0)) return false;
    uint32_t code = extra == 0 ? lead : lead & (0x3f >> extra);
    for (int k = 1; k <= extra; ++k) {
      const unsigned char next = text[i + k];
      if ((next >> 6) != 0x2) return false;
      code = (code << 6) | (next & 0x3f);
    }
    if (code < kMinimum[extra] || code > 0x10ffff || (code >= 0xd800 && code <= 0xdfff)) {
      return false;
    }
    i += extra + 1;
  }
  return true;
}

// Reads the (piece, score) pairs back from a serialised ModelProto: enough of the protobuf
// wire format for the fields BuildSentencePieceModel writes.
class ProtoReader {
 public:
  explicit ProtoReader(std::string_view bytes) : bytes_(bytes) {}
  bool done() const { return pos_ >= bytes_.size(); }
  bool Varint(uint64_t* value) {
    *value = 0;
    for (int shift = 0; shift < 64 && pos_ < bytes_.size(); shift += 7) {
      const unsigned char byte = bytes_[pos_++];
      *value |= static_cast<uint64_t>(byte & 0x7f) << shift;
      if (!(byte & 0x80)) return true;
    }
    return false;
  }
  // Reads one field; length-delimited payloads go to *payload, fixed32 to *fixed.
  bool Field(int* number, int* wire_type, uint64_t* varint, std::string_view* payload,
             uint32_t* fixed) {
    uint64_t tag;
    if (!Varint(&tag)) return false;
    *number = static_cast<int>(tag >> 3);
    *wire_type = static_cast<int>(tag & 7);
    switch (*wire_type) {
      case 0:
        return Varint(varint);
      case 1:
        if (pos_ + 8 > bytes_.size()) return false;
        pos_ += 8;
        return true;
      case 2: {
        uint64_t size;
        if (!Varint(&size) || pos_ + size > bytes_.size()) return false;
        *payload = bytes_.substr(pos_, size);
        pos_ += size;
        return true;
      }
      case 5:
        if (pos_ + 4 > bytes_.size()) return false;
        std::memcpy(fixed, bytes_.data() + pos_, 4);
        pos_ += 4;
        return true;
      default:
        return false;
    }
  }

 private:
  std::string_view bytes_;
  size_t pos_ = 0;
};

struct ModelPiece {
  std::string piece;
  float score = 0;
  int type = ANYRIG_SPM_NORMAL;
};

Result<std::vector<ModelPiece>> ReadPieces(std::string_view model) {
  std::vector<ModelPiece> pieces;
  ProtoReader reader(model);
  while (!reader.done()) {
    int number, wire_type;
    uint64_t varint;
    std::string_view payload;
    uint32_t fixed;
    if (!reader.Field(&number, &wire_type, &varint, &payload, &fixed)) {
      return Status::Error("SentencePiece model: malformed protobuf");
    }
    if (number != 1 || wire_type != 2) continue;
    ModelPiece piece;
    ProtoReader inner(payload);
    while (!inner.done()) {
      if (!inner.Field(&number, &wire_type, &varint, &payload, &fixed)) {
        return Status::Error("SentencePiece model: malformed piece");
      }
      if (number == 1 && wire_type == 2) piece.piece = std::string(payload);
      if (number == 2 && wire_type == 5) std::memcpy(&piece.score, &fixed, 4);
      if (number == 3 && wire_type == 0) piece.type = static_cast<int>(varint);
    }
    pieces.push_back(std::move(piece));
  }
  return pieces;
}

}  // namespace

std::vector<std::string> SpmModule::CandidatePaths(const std::string& program_dir) {
  std::vector<std::string> paths;
  if (const char* env = std::getenv("ANYRIG_SPM_MODULE"); env != nullptr && *env != '\0') {
    paths.push_back(env);
  }
  paths.push_back(program_dir + "/anyrig_spm.so");
  paths.push_back(program_dir + "/../lib/anyrig/anyrig_spm.so");
  paths.push_back(program_dir + "/../lib/x86_64-linux-gnu/anyrig/anyrig_spm.so");
  paths.push_back(ANYRIG_SPM_INSTALL_PATH);
  paths.push_back(ANYRIG_SPM_BUILD_PATH);
  return paths;
}

Result<std::string> SpmModule::Locate(const std::string& program_dir) {
  std::string tried;
  for (const std::string& path : CandidatePaths(program_dir)) {
    if (access(path.c_str(), R_OK) == 0) return path;
    tried += "\n  " + path;
  }
  return Status::Error("SentencePiece module anyrig_spm.so not found; looked at:" + tried +
                       "\n(set ANYRIG_SPM_MODULE to its path)");
}

Result<const SpmModule*> SpmModule::Open(const std::string& path) {
  static std::mutex mutex;
  static std::map<std::string, const SpmModule*> opened;
  std::lock_guard<std::mutex> lock(mutex);
  if (auto it = opened.find(path); it != opened.end()) return it->second;
  // RTLD_DEEPBIND: SentencePiece and its embedded protobuf-lite resolve their own symbols
  // first, never LibTorch's libprotobuf already loaded into the process.
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND);
  if (handle == nullptr) return Status::Error(path + ": dlopen failed: " + dlerror());
  using GetApi = const AnyrigSpmApi* (*)();
  auto get_api = reinterpret_cast<GetApi>(dlsym(handle, ANYRIG_SPM_API_SYMBOL));
  if (get_api == nullptr) return Status::Error(path + ": no symbol " ANYRIG_SPM_API_SYMBOL);
  const AnyrigSpmApi* api = get_api();
  if (api == nullptr || api->version != ANYRIG_SPM_API_VERSION) {
    return Status::Error(path + ": module API version " + std::to_string(api ? api->version : -1) +
                         ", expected " + std::to_string(ANYRIG_SPM_API_VERSION) +
                         " (stale build?)");
  }
  const SpmModule* module = new SpmModule(api, path);  // lives as long as the process
  opened.emplace(path, module);
  return module;
}

Result<const SpmModule*> SpmModule::Get() {
  static const Result<const SpmModule*> module = []() -> Result<const SpmModule*> {
    auto path = Locate(ProgramDir());
    if (!path.ok()) return path.status();
    return Open(*path);
  }();
  return module;
}

Result<std::string> BuildSentencePieceModel(const SpmModule& module,
                                            const std::vector<VocabEntry>& vocab) {
  if (static_cast<int>(vocab.size()) <= kReservedIds) {
    return Status::Error("vocabulary has " + std::to_string(vocab.size()) + " entries");
  }
  // The JavaScript trie keeps the last id of a duplicated piece; earlier copies can never be
  // produced, so they become control pieces with unique placeholder names.
  std::map<std::string, int> last_id;
  for (int i = kReservedIds; i < static_cast<int>(vocab.size()); ++i) last_id[vocab[i].piece] = i;
  std::vector<std::string> pieces(vocab.size());
  std::vector<float> scores(vocab.size(), 0.0f);
  std::vector<int> types(vocab.size(), ANYRIG_SPM_NORMAL);
  for (int i = 0; i < static_cast<int>(vocab.size()); ++i) {
    const bool reserved = i < kReservedIds;
    if (vocab[i].piece.empty() && !reserved) {
      return Status::Error("vocabulary entry " + std::to_string(i) + " is an empty piece");
    }
    if (i == kUnknownId) {
      pieces[i] = "<unk>";
      types[i] = ANYRIG_SPM_UNKNOWN;
    } else if (reserved || last_id[vocab[i].piece] != i) {
      pieces[i] = "<anyrig_reserved_" + std::to_string(i) + ">";
      types[i] = ANYRIG_SPM_CONTROL;
    } else {
      pieces[i] = vocab[i].piece;
      scores[i] = vocab[i].score.value_or(0.0f);  // JavaScript: null + x == x
    }
  }
  std::vector<const char*> piece_pointers;
  for (const std::string& piece : pieces) piece_pointers.push_back(piece.c_str());
  char* model = nullptr;
  size_t model_size = 0;
  char error[512];
  if (module.api().build_unigram_model(static_cast<int>(pieces.size()), piece_pointers.data(),
                                       scores.data(), types.data(), "nfkc", &model, &model_size,
                                       error, sizeof(error)) != 0) {
    return Status::Error(error);
  }
  std::string serialized(model, model_size);
  module.api().free_buffer(model);
  return serialized;
}

void SentencePieceTokenizer::ProcessorDeleter::operator()(AnyrigSpmProcessor* processor) const {
  if (processor != nullptr) api->unload(processor);
}

SentencePieceTokenizer::SentencePieceTokenizer(const SpmModule& module,
                                               AnyrigSpmProcessor* processor)
    : module_(&module), processor_(processor, ProcessorDeleter{&module.api()}) {}

SentencePieceTokenizer::~SentencePieceTokenizer() = default;

Result<SentencePieceTokenizer> SentencePieceTokenizer::Load(const SpmModule& module,
                                                            const std::string& model) {
  auto pieces = ReadPieces(model);
  if (!pieces.ok()) return pieces.status();
  AnyrigSpmProcessor* processor = nullptr;
  char error[512];
  if (module.api().load(model.data(), model.size(), &processor, error, sizeof(error)) != 0) {
    return Status::Error(error);
  }
  SentencePieceTokenizer tokenizer(module, processor);
  tokenizer.zero_score_prefix_piece_.assign(pieces->size(), false);
  for (size_t i = 0; i < pieces->size(); ++i) {
    const ModelPiece& piece = (*pieces)[i];
    if (piece.type != ANYRIG_SPM_NORMAL) continue;
    if (piece.piece == kSeparator) tokenizer.separator_id_ = static_cast<int>(i);
    if (piece.score == 0.0f && piece.piece.size() > 3 && piece.piece.rfind(kSeparator, 0) == 0) {
      tokenizer.zero_score_prefix_piece_[i] = true;
    }
  }
  if (tokenizer.separator_id_ < 0) {
    return Status::Error("SentencePiece model has no piece U+2581 (not a USE vocabulary?)");
  }
  return tokenizer;
}

Result<std::vector<int>> SentencePieceTokenizer::RawEncode(std::string_view text) const {
  std::vector<int32_t> ids(text.size() + 8);
  size_t count = 0;
  char error[512];
  const AnyrigSpmApi& api = module_->api();
  if (api.encode(processor_.get(), text.data(), text.size(), ids.data(), ids.size(), &count, error,
                 sizeof(error)) != 0) {
    return Status::Error(error);
  }
  if (count > ids.size()) {
    ids.resize(count);
    if (api.encode(processor_.get(), text.data(), text.size(), ids.data(), ids.size(), &count,
                   error, sizeof(error)) != 0) {
      return Status::Error(error);
    }
  }
  return std::vector<int>(ids.begin(), ids.begin() + count);
}

Result<std::vector<int>> SentencePieceTokenizer::Encode(std::string_view text) const {
  if (text.empty()) return std::vector<int>();  // the JavaScript tokenizer adds no prefix then
  if (!IsValidUtf8(text)) return Status::Error("text is not valid UTF-8");
  auto ids = RawEncode(std::string(kSeparator) + std::string(text));
  if (!ids.ok()) return ids;
  // The JavaScript Viterbi treats a best score of exactly 0 as "not reached yet", so a
  // zero-score first piece ("\u2581:" and its kin, null scores in vocab.json) always loses to
  // the separator alone followed by the best split of the rest.
  if (!ids->empty() && zero_score_prefix_piece_[(*ids)[0]]) {
    auto rest = RawEncode(text);
    if (!rest.ok()) return rest;
    ids->assign(1, separator_id_);
    ids->insert(ids->end(), rest->begin(), rest->end());
  }
  // Runs of unknown characters become one unknown id, as in the JavaScript tokenizer.
  std::vector<int> merged;
  merged.reserve(ids->size());
  for (int id : *ids) {
    if (id == kUnknownId && !merged.empty() && merged.back() == kUnknownId) continue;
    merged.push_back(id);
  }
  return merged;
}

}  // namespace anyrig::text
