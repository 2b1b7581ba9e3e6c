# sim: scene model and loader, the Embree ray caster, the virtual SICK, the tilt.
# The reference corridor is compiled in so `envrecon run` works from anywhere.
set(ENVRECON_EMBEDDED_SCENE ${PROJECT_SOURCE_DIR}/scenes/cartif_corridor.yaml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${ENVRECON_EMBEDDED_SCENE})
file(READ ${ENVRECON_EMBEDDED_SCENE} ENVRECON_SCENE_TEXT)
configure_file(embedded_scene.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/embedded_scene.cpp @ONLY)

envrecon_library(envrecon_sim
  SOURCES scene.cpp scene_io.cpp scene_yaml_write.cpp scene_generate.cpp furniture.cpp analytic.cpp raycaster.cpp
          laser.cpp line_caster.cpp tilt.cpp odometry.cpp robot.cpp target.cpp calibration.cpp simulate.cpp simulate_dataset.cpp range_sensors.cpp texture.cpp webcam.cpp ${CMAKE_CURRENT_BINARY_DIR}/embedded_scene.cpp
  DEPS envrecon_recon
  PRIVATE_DEPS mujoco::mujoco yaml-cpp embree Threads::Threads ${CMAKE_DL_LIBS})
if(ENVRECON_SANITIZE)
  # The sanitizer build links OSMesa as well, so it is loaded at start as it
  # was before it was opened on first use: with Mesa and LLVM dlopen'ed,
  # LeakSanitizer's stop-the-world tracer died of a segfault at the exit of
  # `envrecon run` (Acquire.ThroughTheEmulatorsEqualsTheSimulatorAndScoresTheSame).
  target_link_libraries(envrecon_sim PRIVATE PkgConfig::OSMESA)
endif()
