# anyrig_render: stick-figure renderer (PNG, ffmpeg video) and the self-contained HTML viewer.
# Skeleton + zlib only: never LibTorch.
find_package(ZLIB REQUIRED)
file(GLOB RENDER_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
add_library(anyrig_render STATIC ${RENDER_SOURCES})
target_link_libraries(anyrig_render PUBLIC anyrig_skeleton PRIVATE ZLIB::ZLIB)
