# app: the command line, the only place that reads flags and config files.
# The commit a run names is looked up at every build (app/git_commit.cmake).
set(ENVRECON_GIT_COMMIT_CPP ${CMAKE_CURRENT_BINARY_DIR}/git_commit.cpp)
add_custom_target(envrecon_git_commit
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${ENVRECON_GIT_COMMIT_CPP} -P ${CMAKE_CURRENT_SOURCE_DIR}/git_commit.cmake
  BYPRODUCTS ${ENVRECON_GIT_COMMIT_CPP}
  COMMENT "envrecon: the source commit")

envrecon_library(envrecon_app
  SOURCES config.cpp commands.cpp calibrate.cpp decode.cpp acquire.cpp ${ENVRECON_GIT_COMMIT_CPP}
  DEPS envrecon_recon envrecon_sim envrecon_eval envrecon_hw envrecon_hw_emu
  PRIVATE_DEPS yaml-cpp embree opencv_core)
add_dependencies(envrecon_app envrecon_git_commit)
target_compile_definitions(envrecon_app PRIVATE ENVRECON_VERSION="${PROJECT_VERSION}")

add_executable(envrecon main.cpp)
envrecon_target_settings(envrecon)
target_link_libraries(envrecon PRIVATE envrecon_app CLI11::CLI11)
