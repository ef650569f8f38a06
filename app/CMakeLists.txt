# app/render: stick-figure renderer and HTML viewer, a library of the program's own.
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/render/CMakeLists.txt")
  add_subdirectory(render)
endif()

# Option parsing shared by every subcommand (a library so tests/app can test it).
add_library(anyrig_cli STATIC cli_args.cc)
target_link_libraries(anyrig_cli PUBLIC anyrig_skeleton)

# The `anyrig` program. Each cmd_*.cc registers its own subcommand (see app/command.h).
file(GLOB APP_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
list(FILTER APP_SOURCES EXCLUDE REGEX "cli_args\\.cc$")
# A torch-free build (-DANYRIG_WITH_TORCH=OFF) has no text encoder: leave its subcommand out.
if(NOT TARGET anyrig_text)
  list(FILTER APP_SOURCES EXCLUDE REGEX "cmd_text\\.cc$")
endif()
add_executable(anyrig ${APP_SOURCES})
target_link_libraries(anyrig PRIVATE anyrig_cli anyrig_skeleton)
foreach(lib anyrig_text anyrig_render anyrig_tokenizer anyrig_generator anyrig_train)
  if(TARGET ${lib})
    target_link_libraries(anyrig PRIVATE ${lib})
    string(TOUPPER ${lib} upper)
    target_compile_definitions(anyrig PRIVATE HAVE_${upper}=1)
  endif()
endforeach()
