# Common settings for envrecon's own targets: warnings as errors, sanitizers.
set(ENVRECON_SANITIZER_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)

function(envrecon_target_settings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wfloat-conversion -Werror)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12 false positive inside std::string at -O3 (GCC bug 105651).
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
  # Headers by their path from the top ("recon/pipeline.h"), in the tree and installed.
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/envrecon>)
  if(ENVRECON_BUILD_FUZZERS)
    # ASan/UBSan everywhere; libFuzzer's coverage only in the parsers' own
    # sources (envrecon_fuzz_coverage below), so the sanitizer build's tests
    # do not pay its 2x in the rest (the tests ran 2.2x slower with it on
    # every library).
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined)
    target_link_options(${target} PUBLIC -fsanitize=address,undefined)
  endif()
  if(ENVRECON_SANITIZE)
    target_compile_options(${target} PRIVATE ${ENVRECON_SANITIZER_FLAGS})
    target_link_options(${target} PUBLIC ${ENVRECON_SANITIZER_FLAGS})
  endif()
endfunction()

# envrecon_library(NAME SOURCES... DEPS ...): one library per module.
function(envrecon_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  envrecon_target_settings(${name})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
endfunction()

# envrecon_module(NAME SOURCES... DEPS ...): a shared module of ours that
# the libraries load on first use (recon/base/module.h), for a dependency whose
# own start-up is long; linked to nothing of ours.
function(envrecon_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} MODULE ${ARG_SOURCES})
  envrecon_target_settings(${name})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
endfunction()

# libFuzzer's coverage (-fsanitize=fuzzer-no-link) for the sources of the
# libraries whose names match one of the patterns (paths relative to the
# library's folder): what the fuzz targets parse and the helpers they parse with.
function(envrecon_fuzz_coverage target)
  get_target_property(sources ${target} SOURCES)
  get_target_property(dir ${target} SOURCE_DIR)
  set(covered "")
  foreach(src ${sources})
    foreach(pattern ${ARGN})
      if(src MATCHES "${pattern}")
        list(APPEND covered ${dir}/${src})
        break()
      endif()
    endforeach()
  endforeach()
  if(covered)
    set_source_files_properties(${covered} TARGET_DIRECTORY ${target} PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
  endif()
endfunction()
