# One *_test.cc per source file, mirroring the source tree: tests/<lib>/<file>_test.cc.
find_package(GTest REQUIRED)
include(GoogleTest)
foreach(lib skeleton text render tokenizer generator train app)
  file(GLOB tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${lib}/*_test.cc")
  if(tests AND (TARGET anyrig_${lib} OR lib STREQUAL "app"))
    add_executable(${lib}_tests ${tests})
    if(lib STREQUAL "app")
      target_link_libraries(${lib}_tests PRIVATE anyrig_skeleton GTest::gtest_main)
      target_compile_definitions(${lib}_tests PRIVATE
        ANYRIG_BINARY="$<TARGET_FILE:anyrig>")
      add_dependencies(${lib}_tests anyrig)
    else()
      target_link_libraries(${lib}_tests PRIVATE anyrig_${lib} GTest::gtest_main)
    endif()
    gtest_discover_tests(${lib}_tests DISCOVERY_TIMEOUT 60
      PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2")
  endif()
endforeach()
