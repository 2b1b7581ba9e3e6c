# app: the command line, the only place that reads flags.
envrecon_library(envrecon_app
  SOURCES commands.cpp calibrate.cpp decode.cpp acquire.cpp sweep.cpp
  DEPS envrecon_recon envrecon_sim envrecon_eval envrecon_hw envrecon_emu
  PRIVATE_DEPS yaml-cpp)

add_executable(envrecon main.cpp)
envrecon_target_settings(envrecon)
target_link_libraries(envrecon PRIVATE envrecon_app CLI11::CLI11)
