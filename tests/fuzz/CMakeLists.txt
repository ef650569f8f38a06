# libFuzzer targets (clang only): cmake -S . -B build-fuzz -DANYRIG_FUZZ=ON
# -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang; then scripts/fuzz.sh runs each one.
# Our code is built with ASan + UBSan and coverage (LibTorch and libhdf5 are Debian's, without).
# -DANYRIG_WITH_TORCH=OFF leaves out the HDF5 loaders' targets (model_fuzz, tokens_fuzz).
foreach(target bvh_fuzz rig_profile_fuzz descriptions_fuzz manifest_fuzz config_fuzz scene_fuzz)
  add_executable(${target} ${target}.cc)
  target_link_libraries(${target} PRIVATE anyrig_skeleton)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
# The model configs are torch-free text: their parsers compiled in directly.
target_sources(config_fuzz PRIVATE "${CMAKE_SOURCE_DIR}/tokenizer/config.cc"
               "${CMAKE_SOURCE_DIR}/tokenizer/config_fields.cc" "${CMAKE_SOURCE_DIR}/generator/config.cc")
if(ANYRIG_WITH_TORCH)
  add_executable(model_fuzz model_fuzz.cc)
  target_link_libraries(model_fuzz PRIVATE anyrig_generator anyrig_tokenizer)
  # the tokens file's reader alone, without the rest of the inference library around it
  add_executable(tokens_fuzz tokens_fuzz.cc "${CMAKE_SOURCE_DIR}/pipeline/tokens_file.cc")
  target_include_directories(tokens_fuzz PRIVATE "${CMAKE_SOURCE_DIR}")
  target_link_libraries(tokens_fuzz PRIVATE anyrig_tokenizer)
  foreach(target model_fuzz tokens_fuzz)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
