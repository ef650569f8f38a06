# train: corpus and feature cache, window sampler, losses, the training loops, data parallelism.
file(GLOB TRAIN_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(anyrig_train STATIC ${TRAIN_SOURCES})
target_include_directories(anyrig_train PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(anyrig_train PUBLIC anyrig_pipeline anyrig_generator anyrig_tokenizer
                      anyrig_text anyrig_skeleton torch hdf5::hdf5)
# c10d's Gloo backend (Debian's LibTorch is built with it; libgloo-dev brings its headers).
find_library(GLOO_LIBRARY gloo REQUIRED)
set_source_files_properties("${CMAKE_CURRENT_SOURCE_DIR}/distributed.cc" PROPERTIES
                            COMPILE_DEFINITIONS USE_C10D_GLOO SKIP_PRECOMPILE_HEADERS ON)
target_link_libraries(anyrig_train PRIVATE ${GLOO_LIBRARY})
target_precompile_headers(anyrig_train PRIVATE <torch/torch.h>)
