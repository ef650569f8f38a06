// Plain C interface of the SentencePiece module (anyrig_spm.so).
//
// Why a module: Debian's libsentencepiece carries its own protobuf-lite (3.14) while LibTorch
// pulls libprotobuf 3.21; linking both into one process crashes in static initialisation
// (DESIGN.md section 9). anyrig_text therefore never links SentencePiece: it dlopen()s this
// module with RTLD_LOCAL | RTLD_DEEPBIND, so SentencePiece binds to its own protobuf, and talks
// to it only through the C types below.
#pragma once

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

// Bumped whenever a field of AnyrigSpmApi changes meaning or layout.
#define ANYRIG_SPM_API_VERSION 1

// Piece types, as in sentencepiece::ModelProto::SentencePiece::Type.
enum AnyrigSpmPieceType {
  ANYRIG_SPM_NORMAL = 1,
  ANYRIG_SPM_UNKNOWN = 2,
  ANYRIG_SPM_CONTROL = 3,
};

typedef struct AnyrigSpmProcessor AnyrigSpmProcessor;

// Every function returns 0 on success; on failure it returns -1 and writes a NUL-terminated
// message into error[0, error_size).
typedef struct AnyrigSpmApi {
  int version;  // ANYRIG_SPM_API_VERSION
  // Serialises a unigram ModelProto with `count` pieces (UTF-8, NUL-terminated), their scores
  // and types, and SentencePiece's built-in normaliser `normalization_rule` ("nfkc",
  // "identity", ...). No dummy prefix is added and whitespace is kept as is (callers add the
  // U+2581 prefix themselves); spaces become U+2581. The buffer is freed with free_buffer.
  int (*build_unigram_model)(int count, const char* const* pieces, const float* scores,
                             const int* types, const char* normalization_rule, char** model,
                             size_t* model_size, char* error, size_t error_size);
  void (*free_buffer)(char* buffer);
  // Loads a serialised ModelProto.
  int (*load)(const char* model, size_t model_size, AnyrigSpmProcessor** processor, char* error,
              size_t error_size);
  void (*unload)(AnyrigSpmProcessor* processor);
  // Normalises and encodes UTF-8 text. Writes at most `capacity` ids and sets *count to the
  // number of ids the text has (call again with a larger buffer if *count > capacity).
  int (*encode)(const AnyrigSpmProcessor* processor, const char* text, size_t text_size,
                int32_t* ids, size_t capacity, size_t* count, char* error, size_t error_size);
} AnyrigSpmApi;

// The module's only exported symbol.
const AnyrigSpmApi* anyrig_spm_api(void);
#define ANYRIG_SPM_API_SYMBOL "anyrig_spm_api"

#ifdef __cplusplus
}
#endif
