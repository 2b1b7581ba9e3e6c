# recon: the data model and its I/O, and the reconstruction pipeline.
# It must never see sim/ or hw/: its link list below is the check.
envrecon_library(envrecon_recon
  SOURCES error.cpp log.cpp memory.cpp range_word.cpp rig.cpp text_io.cpp json_io.cpp dataset.cpp
          cloud.cpp normals.cpp plane.cpp segment.cpp reconstruct.cpp ply.cpp regions.cpp vrml.cpp cloud_io.cpp tsai.cpp planar_calib.cpp mosaic.cpp
          camera.cpp image_io.cpp module.cpp texture.cpp gltf.cpp registration.cpp range_calib.cpp view_refine.cpp
  DEPS Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE_DEPS CGAL::CGAL Ceres::ceres PkgConfig::CMINPACK opencv_core opencv_imgproc opencv_calib3d ${CMAKE_DL_LIBS})

# OpenImageIO in a module of its own, loaded on the first image (its 262
# shared libraries took 0.4 s of every start).
envrecon_module(envrecon_image SOURCES image_module.cpp DEPS OpenImageIO::OpenImageIO)
add_dependencies(envrecon_recon envrecon_image)
set_source_files_properties(image_io.cpp PROPERTIES COMPILE_DEFINITIONS "ENVRECON_IMAGE_MODULE=\"$<TARGET_FILE:envrecon_image>\"")
