# generator: text -> 6 layers of motion tokens (masked + residual transformers, length estimator).
file(GLOB GENERATOR_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(anyrig_generator STATIC ${GENERATOR_SOURCES})
target_include_directories(anyrig_generator PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(anyrig_generator PUBLIC anyrig_tokenizer anyrig_skeleton torch hdf5::hdf5)
target_precompile_headers(anyrig_generator PRIVATE <torch/torch.h>)
