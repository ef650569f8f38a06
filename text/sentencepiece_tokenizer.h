// SentencePiece tokenizer giving the ids of the Universal Sentence Encoder Lite JavaScript
// tokenizer (@energetic-ai/embeddings): NFKC, a U+2581 prefix, spaces as U+2581, unigram
// Viterbi over vocab.json's scores, runs of unknown characters merged into one id 0.
//
// SentencePiece itself runs in anyrig_spm.so, loaded with dlopen (see spm_module_api.h).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "skeleton/status.h"

struct AnyrigSpmApi;
struct AnyrigSpmProcessor;

namespace anyrig::text {

// The dlopen()ed SentencePiece module. One per process; never unloaded.
class SpmModule {
 public:
  // Paths tried, in order: $ANYRIG_SPM_MODULE; next to the running program, and
  // <program dir>/../lib/anyrig/ (an installed tree); the install prefix chosen at configure
  // time; the build tree.
  static std::vector<std::string> CandidatePaths(const std::string& program_dir);
  // The first candidate that exists, or an error listing all of them.
  static Result<std::string> Locate(const std::string& program_dir);
  // Loads (once) the module found by Locate() for the running program.
  static Result<const SpmModule*> Get();
  // Loads a module from an explicit path (tests use it); the handle is kept for the process.
  static Result<const SpmModule*> Open(const std::string& path);

  const AnyrigSpmApi& api() const { return *api_; }
  const std::string& path() const { return path_; }

 private:
  SpmModule(const AnyrigSpmApi* api, std::string path) : api_(api), path_(std::move(path)) {}
  const AnyrigSpmApi* api_;
  std::string path_;
};

// One vocabulary entry of vocab.json: [piece, score]; some scores are null there.
struct VocabEntry {
  std::string piece;
  std::optional<float> score;
};

// Ids 0-5 of vocab.json are reserved (0 = unknown).
inline constexpr int kReservedIds = 6;
inline constexpr int kUnknownId = 0;

// Builds the serialised SentencePiece model that reproduces the JavaScript tokenizer on
// `vocab` (vocab.json, in order): reserved ids become control pieces, duplicated pieces keep
// their last id (as the JavaScript trie does), null scores count as 0.
Result<std::string> BuildSentencePieceModel(const SpmModule& module,
                                            const std::vector<VocabEntry>& vocab);

class SentencePieceTokenizer {
 public:
  // `model` is a serialised ModelProto made by BuildSentencePieceModel.
  static Result<SentencePieceTokenizer> Load(const SpmModule& module, const std::string& model);
  SentencePieceTokenizer(SentencePieceTokenizer&&) = default;
  SentencePieceTokenizer& operator=(SentencePieceTokenizer&&) = default;
  ~SentencePieceTokenizer();

  // Token ids of UTF-8 `text`; empty text gives no ids. Error on invalid UTF-8.
  Result<std::vector<int>> Encode(std::string_view text) const;

 private:
  struct ProcessorDeleter {
    const AnyrigSpmApi* api;
    void operator()(AnyrigSpmProcessor* processor) const;
  };
  SentencePieceTokenizer(const SpmModule& module, AnyrigSpmProcessor* processor);
  Result<std::vector<int>> RawEncode(std::string_view text) const;

  const SpmModule* module_;
  std::unique_ptr<AnyrigSpmProcessor, ProcessorDeleter> processor_;
  int separator_id_ = -1;                      // the piece U+2581 alone
  std::vector<bool> zero_score_prefix_piece_;  // by id: starts with U+2581, score 0, not alone
};

}  // namespace anyrig::text
