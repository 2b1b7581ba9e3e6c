# app: the command line, the only place that reads flags and config files.
execute_process(COMMAND git rev-parse --short HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE ENVRECON_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT ENVRECON_GIT_COMMIT)
  set(ENVRECON_GIT_COMMIT "unknown")
endif()

envrecon_library(envrecon_app
  SOURCES config.cpp commands.cpp calibrate.cpp decode.cpp acquire.cpp
  DEPS envrecon_recon envrecon_sim envrecon_eval envrecon_hw envrecon_hw_emu
  PRIVATE_DEPS yaml-cpp embree opencv_core)
target_compile_definitions(envrecon_app PRIVATE ENVRECON_VERSION="${PROJECT_VERSION}"
                                                ENVRECON_GIT_COMMIT="${ENVRECON_GIT_COMMIT}")

add_executable(envrecon main.cpp)
envrecon_target_settings(envrecon)
target_link_libraries(envrecon PRIVATE envrecon_app CLI11::CLI11)
