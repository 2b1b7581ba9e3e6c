# recon: the data model and its I/O, and the reconstruction pipeline.
# It must never see sim/ or hw/: its link list below is the check (and the
# layering test, scripts/check-layers, checks the includes).
#   base/          errors, logging, JSON and text parsing, modules, threads
#   data/          the data model: range words, rig, camera, dataset, clouds
#   io/            file formats: PLY, PCD/XYZ, images, VRML, OBJ, glTF, the output folder
#   geometry/      normals, planes, segmentation (Table I), regions and contours
#   registration/  station registration (point-to-plane ICP)
#   texture/       mosaics, view refinement, plane textures
#   calib/         camera (Tsai, planar) and scanner range calibration
#   pipeline.*     the whole reconstruction, dataset or cloud to result

# The commit a run names is looked up at every build (cmake/git_commit.cmake),
# not at configure time.
set(ENVRECON_GIT_COMMIT_CPP ${CMAKE_CURRENT_BINARY_DIR}/git_commit.cpp)
add_custom_target(envrecon_git_commit
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${ENVRECON_GIT_COMMIT_CPP} -P ${PROJECT_SOURCE_DIR}/cmake/git_commit.cmake
  BYPRODUCTS ${ENVRECON_GIT_COMMIT_CPP}
  COMMENT "envrecon: the source commit")

envrecon_library(envrecon_recon
  SOURCES base/error.cpp base/version.cpp ${ENVRECON_GIT_COMMIT_CPP} base/log.cpp base/memory.cpp base/module.cpp base/text_io.cpp base/json_io.cpp
          data/range_word.cpp data/rig.cpp data/camera.cpp data/dataset.cpp data/cloud.cpp
          io/ply.cpp io/cloud_io.cpp io/image_io.cpp io/vrml.cpp io/gltf.cpp io/recon_files.cpp io/scan3dtk.cpp io/bag.cpp
          geometry/normals.cpp geometry/plane.cpp geometry/segment.cpp geometry/regions.cpp geometry/objects.cpp geometry/object_mesh.cpp
          registration/registration.cpp
          texture/texture.cpp texture/mosaic.cpp texture/view_refine.cpp texture/sphere_mosaic.cpp
          calib/tsai.cpp calib/planar_calib.cpp calib/range_calib.cpp calib/camera_file.cpp
          pipeline.cpp
  DEPS Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS CGAL::CGAL Ceres::ceres PkgConfig::CMINPACK opencv_core opencv_imgproc opencv_calib3d ${CMAKE_DL_LIBS})

add_dependencies(envrecon_recon envrecon_git_commit)
set_source_files_properties(base/version.cpp PROPERTIES COMPILE_DEFINITIONS "ENVRECON_VERSION=\"${PROJECT_VERSION}\"")
set_source_files_properties(base/module.cpp PROPERTIES COMPILE_DEFINITIONS
  "ENVRECON_MODULE_INSTALL_DIR=\"${CMAKE_INSTALL_PREFIX}/${ENVRECON_MODULE_DIR}\";ENVRECON_MODULE_RELATIVE_DIR=\"${ENVRECON_MODULE_DIR}\"")

# OpenImageIO in a module of its own, loaded on the first image (its 262
# shared libraries took 0.4 s of every start).
envrecon_module(envrecon_image SOURCES io/image_module.cpp DEPS OpenImageIO::OpenImageIO)
add_dependencies(envrecon_recon envrecon_image)

# ROS bags in a module of their own too (rosbag and tf2: 24 shared libraries).
envrecon_module(envrecon_bag SOURCES io/bag_module.cpp DEPS ${ENVRECON_ROS_LIBRARIES})
target_include_directories(envrecon_bag SYSTEM PRIVATE ${ENVRECON_ROS_INCLUDE_DIRS})
# ROS 1's generated message headers use std::allocator<void>::rebind, gone in C++20.
set_target_properties(envrecon_bag PROPERTIES CXX_STANDARD 17)
add_dependencies(envrecon_recon envrecon_bag)
set_source_files_properties(io/bag.cpp PROPERTIES COMPILE_DEFINITIONS "ENVRECON_BAG_MODULE=\"$<TARGET_FILE:envrecon_bag>\"")
set_source_files_properties(io/image_io.cpp PROPERTIES COMPILE_DEFINITIONS "ENVRECON_IMAGE_MODULE=\"$<TARGET_FILE:envrecon_image>\"")
if(ENVRECON_SANITIZE)
  # The sanitizer build links OpenImageIO at start too (as sim/ does OSMesa):
  # loaded by the module after threads had run, its libraries' thread-local
  # storage (Boost's thread_specific_ptr, glib) made LeakSanitizer's tracer
  # die of a segfault scanning TLS at the exit of `envrecon evaluate`
  # (Acquire.ThroughTheEmulatorsEqualsTheSimulatorAndScoresTheSame).
  target_link_libraries(envrecon_recon PRIVATE OpenImageIO::OpenImageIO)
endif()
