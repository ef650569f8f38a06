// anyrig_spm.so: the only code in anyrig that links SentencePiece (see spm_module_api.h).
// It writes unigram ModelProtos by hand (the protobuf wire format of the few fields we need,
// since Debian ships no sentencepiece_model.pb.h) and wraps SentencePieceProcessor.
#include <sentencepiece_processor.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "text/spm_module_api.h"

// Exported by libsentencepiece_train; its header is not installed by Debian. It returns the
// precompiled character map of a built-in normalisation rule such as "nfkc".
namespace sentencepiece::normalizer {
class Builder {
 public:
  using CharsMap = std::map<std::vector<uint32_t>, std::vector<uint32_t>>;
  static util::Status GetPrecompiledCharsMap(std::string_view name, std::string* output);
  static util::Status DecompileCharsMap(std::string_view blob, CharsMap* chars_map);
  static util::Status CompileCharsMap(const CharsMap& chars_map, std::string* output);
};
}  // namespace sentencepiece::normalizer

namespace sentencepiece::logging {
void SetMinLogLevel(int level);  // exported by libsentencepiece; 3 = FATAL only
}  // namespace sentencepiece::logging

struct AnyrigSpmProcessor {
  sentencepiece::SentencePieceProcessor processor;
};

namespace {

int Fail(const std::string& message, char* error, size_t error_size) {
  if (error != nullptr && error_size > 0) {
    const size_t n = std::min(message.size(), error_size - 1);
    std::memcpy(error, message.data(), n);
    error[n] = '\0';
  }
  return -1;
}

// Minimal protobuf writer: varints, length-delimited fields and fixed32 floats.
class ProtoWriter {
 public:
  void Varint(uint64_t value) {
    while (value >= 0x80) {
      bytes_.push_back(static_cast<char>((value & 0x7f) | 0x80));
      value >>= 7;
    }
    bytes_.push_back(static_cast<char>(value));
  }
  void Tag(int field, int wire_type) { Varint((static_cast<uint64_t>(field) << 3) | wire_type); }
  void VarintField(int field, uint64_t value) {
    Tag(field, 0);
    Varint(value);
  }
  void BytesField(int field, std::string_view value) {
    Tag(field, 2);
    Varint(value.size());
    bytes_.append(value.data(), value.size());
  }
  void FloatField(int field, float value) {
    Tag(field, 5);
    uint32_t bits;
    std::memcpy(&bits, &value, sizeof(bits));
    for (int i = 0; i < 4; ++i) bytes_.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
  }
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};

// SentencePiece's "nfkc" map rewrites the NFKD form of each character to its NFKC form
// ("o\u0302\u0301" -> U+1ED1) but not a precomposed character followed by a mark
// ("\u00f4\u0301"), which NFKC composes too. For every rule whose source starts with a
// sequence that itself maps to one character, add the rule with that character in front.
sentencepiece::util::Status ComposeAfterPrecomposed(std::string* charsmap) {
  using sentencepiece::normalizer::Builder;
  Builder::CharsMap map;
  auto status = Builder::DecompileCharsMap(*charsmap, &map);
  if (!status.ok()) return status;
  for (int round = 0; round < 3; ++round) {  // ô + ́ then ố + ̣ ... (marks stack)
    Builder::CharsMap added;
    for (const auto& [source, target] : map) {
      for (size_t k = 2; k < source.size(); ++k) {
        auto prefix = map.find(std::vector<uint32_t>(source.begin(), source.begin() + k));
        if (prefix == map.end() || prefix->second.size() != 1) continue;
        std::vector<uint32_t> key = prefix->second;
        key.insert(key.end(), source.begin() + k, source.end());
        if (!map.count(key)) added.emplace(std::move(key), target);
      }
    }
    if (added.empty()) break;
    map.insert(added.begin(), added.end());
  }
  // Likewise a compatibility expansion followed by a mark: NFKC composes the mark with the
  // expansion's last letter ("\u2116\u0301" -> "N\u00f3", "\ufb01\u0308" -> "f\u00ef").
  std::map<uint32_t, std::vector<const Builder::CharsMap::value_type*>> compositions;
  for (const auto& rule : map) {
    if (rule.first.size() >= 2 && rule.second.size() == 1) {
      compositions[rule.first[0]].push_back(&rule);
    }
  }
  Builder::CharsMap expanded;
  for (const auto& [source, target] : map) {
    if (source.size() != 1 || target.size() < 2) continue;
    auto it = compositions.find(target.back());
    if (it == compositions.end()) continue;
    for (const auto* composition : it->second) {
      std::vector<uint32_t> key = source;
      key.insert(key.end(), composition->first.begin() + 1, composition->first.end());
      std::vector<uint32_t> value(target.begin(), target.end() - 1);
      value.push_back(composition->second[0]);
      if (!map.count(key)) expanded.emplace(std::move(key), std::move(value));
    }
  }
  map.insert(expanded.begin(), expanded.end());
  return Builder::CompileCharsMap(map, charsmap);
}

int BuildUnigramModel(int count, const char* const* pieces, const float* scores, const int* types,
                      const char* normalization_rule, char** model, size_t* model_size, char* error,
                      size_t error_size) {
  try {
    if (count <= 0 || pieces == nullptr || scores == nullptr || types == nullptr) {
      return Fail("build_unigram_model: empty vocabulary", error, error_size);
    }
    ProtoWriter proto;
    for (int i = 0; i < count; ++i) {
      ProtoWriter piece;  // ModelProto.SentencePiece
      piece.BytesField(1, pieces[i]);
      piece.FloatField(2, scores[i]);
      piece.VarintField(3, static_cast<uint64_t>(types[i]));
      proto.BytesField(1, piece.bytes());
    }
    ProtoWriter trainer;  // TrainerSpec: unigram; unk 0, bos 1, eos 2 are the defaults.
    trainer.VarintField(3, 1);
    trainer.VarintField(4, static_cast<uint64_t>(count));
    proto.BytesField(2, trainer.bytes());

    const std::string rule = normalization_rule != nullptr ? normalization_rule : "identity";
    std::string charsmap;
    const auto status = sentencepiece::normalizer::Builder::GetPrecompiledCharsMap(rule, &charsmap);
    if (!status.ok()) {
      return Fail("normalization rule '" + rule + "': " + status.ToString(), error, error_size);
    }
    if (rule == "nfkc") {
      const auto extended = ComposeAfterPrecomposed(&charsmap);
      if (!extended.ok()) return Fail("nfkc: " + extended.ToString(), error, error_size);
    }
    ProtoWriter normalizer;  // NormalizerSpec
    normalizer.BytesField(1, rule);
    normalizer.BytesField(2, charsmap);
    normalizer.VarintField(3, 0);  // add_dummy_prefix: the caller adds U+2581 itself
    normalizer.VarintField(4, 0);  // remove_extra_whitespaces: keep every space
    normalizer.VarintField(5, 1);  // escape_whitespaces: ' ' -> U+2581
    proto.BytesField(3, normalizer.bytes());

    *model_size = proto.bytes().size();
    *model = static_cast<char*>(std::malloc(*model_size));
    if (*model == nullptr) return Fail("out of memory", error, error_size);
    std::memcpy(*model, proto.bytes().data(), *model_size);
    return 0;
  } catch (const std::exception& e) {
    return Fail(std::string("build_unigram_model: ") + e.what(), error, error_size);
  }
}

void FreeBuffer(char* buffer) { std::free(buffer); }

int Load(const char* model, size_t model_size, AnyrigSpmProcessor** processor, char* error,
         size_t error_size) {
  try {
    auto loaded = std::make_unique<AnyrigSpmProcessor>();
    const auto status =
        loaded->processor.LoadFromSerializedProto(std::string_view(model, model_size));
    if (!status.ok()) return Fail("SentencePiece: " + status.ToString(), error, error_size);
    *processor = loaded.release();
    return 0;
  } catch (const std::exception& e) {
    return Fail(std::string("SentencePiece load: ") + e.what(), error, error_size);
  }
}

void Unload(AnyrigSpmProcessor* processor) { delete processor; }

int Encode(const AnyrigSpmProcessor* processor, const char* text, size_t text_size, int32_t* ids,
           size_t capacity, size_t* count, char* error, size_t error_size) {
  try {
    std::vector<int> encoded;
    const auto status = processor->processor.Encode(std::string_view(text, text_size), &encoded);
    if (!status.ok()) return Fail("SentencePiece: " + status.ToString(), error, error_size);
    *count = encoded.size();
    for (size_t i = 0; i < encoded.size() && i < capacity; ++i) ids[i] = encoded[i];
    return 0;
  } catch (const std::exception& e) {
    return Fail(std::string("SentencePiece encode: ") + e.what(), error, error_size);
  }
}

const AnyrigSpmApi kApi = {
    ANYRIG_SPM_API_VERSION, BuildUnigramModel, FreeBuffer, Load, Unload, Encode};

}  // namespace

extern "C" __attribute__((visibility("default"))) const AnyrigSpmApi* anyrig_spm_api(void) {
  // Under RTLD_DEEPBIND, SentencePiece binds std::cerr to libstdc++'s own object, not the
  // program's copy-relocated one that was initialised, so any log line would crash. Its log
  // lines are informational (errors come back as Status), hence: none.
  sentencepiece::logging::SetMinLogLevel(3);
  return &kApi;
}
