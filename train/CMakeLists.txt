# train: corpus and feature cache, window sampler, losses, the training loop.
file(GLOB TRAIN_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(anyrig_train STATIC ${TRAIN_SOURCES})
target_include_directories(anyrig_train PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(anyrig_train PUBLIC anyrig_generator anyrig_tokenizer anyrig_text anyrig_skeleton torch hdf5::hdf5)
target_precompile_headers(anyrig_train PRIVATE <torch/torch.h>)
