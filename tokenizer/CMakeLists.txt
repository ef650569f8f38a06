# tokenizer: the SATA network (RVQ-VAE / VAE), differentiable FK, the model file.
file(GLOB TOKENIZER_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(anyrig_tokenizer STATIC ${TOKENIZER_SOURCES})
target_include_directories(anyrig_tokenizer PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(anyrig_tokenizer PUBLIC anyrig_skeleton torch hdf5::hdf5 yaml-cpp)
target_precompile_headers(anyrig_tokenizer PRIVATE <torch/torch.h>)
