# text: the sentence encoder (Universal Sentence Encoder Lite in LibTorch, SentencePiece ids).
#
# SentencePiece lives in its own module, anyrig_spm.so, loaded at run time with
# dlopen(RTLD_LOCAL | RTLD_DEEPBIND): its embedded protobuf-lite must never meet LibTorch's
# libprotobuf in one symbol scope (DESIGN.md section 9). anyrig_text never links it.
include(GNUInstallDirs)

find_library(SENTENCEPIECE_TRAIN_LIBRARY sentencepiece_train REQUIRED
  HINTS ${SentencePiece_LIBRARY_DIRS})
add_library(anyrig_spm MODULE spm_module.cc)
set_target_properties(anyrig_spm PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(anyrig_spm PRIVATE "${CMAKE_SOURCE_DIR}")
# -Wl,--no-undefined: a missing symbol fails the build, not the first dlopen.
target_link_libraries(anyrig_spm PRIVATE PkgConfig::SentencePiece ${SENTENCEPIECE_TRAIN_LIBRARY}
  -Wl,--no-undefined)
install(TARGETS anyrig_spm LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}/anyrig")

add_library(anyrig_text STATIC
  sentence_encoder.cc
  sentencepiece_tokenizer.cc
  tfjs_converter.cc
  use_lite.cc
  weight_file.cc)
target_include_directories(anyrig_text PUBLIC "${CMAKE_SOURCE_DIR}")
# torch is PUBLIC for programs and tests that build tensors; no public header includes it.
target_link_libraries(anyrig_text PUBLIC anyrig_skeleton torch PRIVATE hdf5::hdf5 ${CMAKE_DL_LIBS})
target_compile_definitions(anyrig_text PRIVATE
  ANYRIG_SPM_BUILD_PATH="$<TARGET_FILE:anyrig_spm>"
  ANYRIG_SPM_INSTALL_PATH="${CMAKE_INSTALL_FULL_LIBDIR}/anyrig/anyrig_spm.so")
target_precompile_headers(anyrig_text PRIVATE <torch/torch.h>)
add_dependencies(anyrig_text anyrig_spm)
