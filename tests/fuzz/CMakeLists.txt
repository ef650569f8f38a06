# libFuzzer targets (clang only): cmake -S . -B build-fuzz -DANYRIG_FUZZ=ON
# -DANYRIG_WITH_TORCH=OFF -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang; then
# scripts/fuzz.sh runs each one. The parsers are built with ASan + UBSan and coverage.
foreach(target bvh_fuzz rig_profile_fuzz descriptions_fuzz manifest_fuzz config_fuzz)
  add_executable(${target} ${target}.cc)
  target_link_libraries(${target} PRIVATE anyrig_skeleton)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
# The model configs are torch-free text: their parsers compiled in directly.
target_sources(config_fuzz PRIVATE "${CMAKE_SOURCE_DIR}/tokenizer/config.cc"
               "${CMAKE_SOURCE_DIR}/tokenizer/config_fields.cc" "${CMAKE_SOURCE_DIR}/generator/config.cc")
