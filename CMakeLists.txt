cmake_minimum_required(VERSION 3.18)
project(anyrig VERSION 0.2.0 LANGUAGES C CXX)  # C is needed by FindHDF5

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Static libraries also go into the LibTorch module (app/torch_module.h).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

option(ANYRIG_WITH_TORCH "Build the LibTorch parts (text encoder, models, training)" ON)
option(ANYRIG_BUILD_TESTS "Build the GoogleTest suite" ON)
option(ANYRIG_FUZZ "Build only the parsers and loaders and their libFuzzer targets (clang; tests/fuzz)" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)

# Where the shared data folder lives (tests that read the real corpus skip without it).
set(ANYRIG_SHARED_DIR "${CMAKE_SOURCE_DIR}/../shared" CACHE PATH "Folder holding data/")
add_compile_definitions(
  ANYRIG_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  ANYRIG_SHARED_DIR="${ANYRIG_SHARED_DIR}")

# Every library is one top-level folder; `#include "skeleton/bvh.h"` style paths.
if(ANYRIG_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ANYRIG_FUZZ needs clang++ (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
  add_subdirectory(skeleton)
  if(ANYRIG_WITH_TORCH)  # the HDF5 model, checkpoint and tokens loaders (tests/fuzz)
    find_package(Torch REQUIRED)
    find_package(HDF5 REQUIRED COMPONENTS C CXX)
    add_subdirectory(tokenizer)
    add_subdirectory(generator)
  endif()
  add_subdirectory(tests/fuzz)
  return()
endif()
add_subdirectory(skeleton)
add_subdirectory(render)  # stick figures, PNG, video and the HTML viewer: skeleton + zlib only
if(ANYRIG_WITH_TORCH)
  find_package(Torch REQUIRED)
  find_package(HDF5 REQUIRED COMPONENTS C CXX)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(SentencePiece REQUIRED IMPORTED_TARGET sentencepiece)
  foreach(dir text tokenizer generator pipeline train)
    if(EXISTS "${CMAKE_SOURCE_DIR}/${dir}/CMakeLists.txt")
      add_subdirectory(${dir})
    endif()
  endforeach()
endif()
add_subdirectory(app)
if(EXISTS "${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt")
  add_subdirectory(bench)
endif()

if(ANYRIG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
