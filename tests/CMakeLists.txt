# One test binary per area; tests mirror the source tree.
include(GoogleTest)
function(envrecon_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  envrecon_target_settings(${name})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    ENVRECON_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    ENVRECON_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
    ENVRECON_BINARY="$<TARGET_FILE:envrecon>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()
