include(GNUInstallDirs)

# Option parsing and dispatch shared by every subcommand (a library so tests/app can test it).
add_library(anyrig_cli STATIC cli_args.cc command.cc)
target_link_libraries(anyrig_cli PUBLIC anyrig_skeleton)

# Subcommands that need LibTorch; they run inside anyrig_torch.so (see app/torch_module.h).
set(TORCH_COMMAND_SOURCES cmd_text.cc)
foreach(src cmd_train.cc cmd_codec.cc cmd_eval.cc cmd_bench.cc cmd_generate.cc cmd_eval_generator.cc cmd_eval_rigs.cc cmd_eval_prompts.cc)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${src}")
    list(APPEND TORCH_COMMAND_SOURCES ${src})
  endif()
endforeach()

# The `anyrig` program. Each cmd_*.cc registers its own subcommand (see app/command.h).
file(GLOB APP_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cc")
list(FILTER APP_SOURCES EXCLUDE REGEX "/(cli_args|command|torch_module_main|torch_commands)\\.cc$")
foreach(src ${TORCH_COMMAND_SOURCES})
  list(FILTER APP_SOURCES EXCLUDE REGEX "/${src}$")
endforeach()
add_executable(anyrig ${APP_SOURCES})
target_link_libraries(anyrig PRIVATE anyrig_cli anyrig_skeleton)
if(TARGET anyrig_render)
  target_link_libraries(anyrig PRIVATE anyrig_render)
endif()

# A torch-free build (-DANYRIG_WITH_TORCH=OFF) has no text encoder and no module.
if(TARGET anyrig_text)
  add_library(anyrig_torch MODULE torch_module_main.cc ${TORCH_COMMAND_SOURCES})
  set_target_properties(anyrig_torch PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  # -Bsymbolic: the module's own command table, never the program's.
  target_link_libraries(anyrig_torch PRIVATE anyrig_cli anyrig_skeleton -Wl,-Bsymbolic
    -Wl,--no-undefined)
  foreach(lib anyrig_text anyrig_tokenizer anyrig_generator anyrig_pipeline anyrig_train)
    if(TARGET ${lib})
      target_link_libraries(anyrig_torch PRIVATE ${lib})
    endif()
  endforeach()
  target_sources(anyrig PRIVATE torch_commands.cc)
  target_link_libraries(anyrig PRIVATE ${CMAKE_DL_LIBS})
  target_compile_definitions(anyrig PRIVATE
    ANYRIG_TORCH_MODULE_BUILD_PATH="$<TARGET_FILE:anyrig_torch>")
  add_dependencies(anyrig anyrig_torch)
  install(TARGETS anyrig_torch LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}/anyrig")
endif()
