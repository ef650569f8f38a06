# pipeline: inference on BVH files, without the trainer: rig preparation, the motion codec
# (tokenize, detokenize, reconstruct, retarget), text -> motion, the tokens file format.
file(GLOB PIPELINE_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(anyrig_pipeline STATIC ${PIPELINE_SOURCES})
target_include_directories(anyrig_pipeline PUBLIC "${CMAKE_SOURCE_DIR}")
target_link_libraries(anyrig_pipeline PUBLIC anyrig_generator anyrig_tokenizer anyrig_text
                      anyrig_skeleton torch hdf5::hdf5)
target_precompile_headers(anyrig_pipeline PRIVATE <torch/torch.h>)
