cmake_minimum_required(VERSION 3.25)
project(envrecon VERSION 0.1.0 LANGUAGES CXX)

# Never force a build type; say which one is used.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  message(STATUS "envrecon: no CMAKE_BUILD_TYPE given (use -DCMAKE_BUILD_TYPE=Release for speed)")
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# The main job (scripts/run) needs only the executable and its modules; the
# tests and benchmarks are built for scripts/test (scripts/build --tests).
option(ENVRECON_BUILD_TESTS "Build the GoogleTest suites" OFF)
option(ENVRECON_BUILD_BENCH "Build the Google Benchmark programs" OFF)
option(ENVRECON_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ENVRECON_BUILD_FUZZERS "Build the libFuzzer targets (needs clang)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Link only the libraries a binary uses: Debian's GCC does this by default,
# its clang does not, and the sanitizer build's executables then loaded 295
# shared libraries (OpenCV's videoio pulls in GStreamer, FFmpeg and GDAL) and
# took 0.67 s to print their version, against 54 and 0.02 s in Release.
add_link_options(LINKER:--as-needed)

include(GNUInstallDirs)
# Where the modules (recon/base/module.h) are installed, relative to the prefix.
set(ENVRECON_MODULE_DIR ${CMAKE_INSTALL_LIBDIR}/envrecon)
include(cmake/EnvreconTarget.cmake)

# Every dependency is a Debian 12 package (scripts/install-deps); REQUIRED so a
# missing one fails the configure step loudly.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(embree 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core calib3d imgproc quality videoio)  # FileStorage camera files, multi-view calibration, V4L2 webcams
find_package(Ceres 2.1 REQUIRED)  # Levenberg-Marquardt (calibration); its autodiff headers in recon/calib/tsai.cpp alone
find_package(CGAL REQUIRED)  # header-only; its Delaunay triangulations live in recon/geometry/regions.cpp alone
find_package(OpenImageIO 2.4 REQUIRED)  # image files: scene textures, camera frames, texture atlases
find_package(mujoco 2.2 REQUIRED)  # the robot: tilt dynamics, driving between stations (sim/robot.cpp alone)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CMINPACK REQUIRED IMPORTED_TARGET cminpack)  # MINPACK's lmdif: Tsai staged as Willson's reference code (recon/calib/tsai.cpp)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
# ROS 1 bags (recon/io/bag_module.cpp alone, a module loaded on first use):
# Debian's librosbag-storage-dev, libsensor-msgs-dev, libtf2-dev, libtf2-msgs-dev.
# Their pkg-config files name a pluginlib.pc Debian does not ship, so the
# libraries are found one by one.
set(ENVRECON_ROS_LIBRARIES "")
foreach(lib rosbag_storage roscpp_serialization rostime cpp_common tf2 console_bridge)
  find_library(ENVRECON_ROS_${lib} ${lib})
  if(NOT ENVRECON_ROS_${lib})
    message(FATAL_ERROR "lib${lib} not found: scripts/install-deps installs librosbag-storage-dev, libsensor-msgs-dev, libtf2-dev and libtf2-msgs-dev")
  endif()
  list(APPEND ENVRECON_ROS_LIBRARIES ${ENVRECON_ROS_${lib}})
endforeach()
foreach(header rosbag/bag.h sensor_msgs/LaserScan.h sensor_msgs/JointState.h tf2_msgs/TFMessage.h tf2/buffer_core.h)
  string(MAKE_C_IDENTIFIER ${header} id)
  find_path(ENVRECON_ROS_${id} ${header})
  if(NOT ENVRECON_ROS_${id})
    message(FATAL_ERROR "${header} not found: scripts/install-deps installs librosbag-storage-dev, libsensor-msgs-dev, libtf2-dev and libtf2-msgs-dev")
  endif()
endforeach()
# rosbag/bag.h reaches pluginlib, whose Debian package (ROS 2 layout) keeps
# its headers one folder down, as do those it includes.
set(ENVRECON_ROS_INCLUDE_DIRS "")
foreach(dir pluginlib class_loader rcpputils rcutils ament_index_cpp)
  if(NOT EXISTS /usr/include/${dir}/${dir})
    message(FATAL_ERROR "/usr/include/${dir}/${dir} not found: scripts/install-deps installs librosbag-storage-dev (and with it ${dir})")
  endif()
  list(APPEND ENVRECON_ROS_INCLUDE_DIRS /usr/include/${dir})
endforeach()
pkg_check_modules(CMARK REQUIRED IMPORTED_TARGET libcmark-gfm)  # report.html from report.md (eval/html.cpp)  # the virtual webcam's offscreen renderer (sim/webcam.cpp)

add_subdirectory(recon)
add_subdirectory(sim)
add_subdirectory(hw)
add_subdirectory(emu)
add_subdirectory(eval)
add_subdirectory(app)

# Installed: the executable, its modules, the libraries with their headers
# and a CMake package (find_package(envrecon), envrecon::recon ...).
include(CMakePackageConfigHelpers)
set(ENVRECON_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/envrecon)
foreach(lib recon sim hw emu eval)
  set_target_properties(envrecon_${lib} PROPERTIES EXPORT_NAME ${lib})
  add_library(envrecon::${lib} ALIAS envrecon_${lib})
endforeach()
install(TARGETS envrecon_recon envrecon_sim envrecon_hw envrecon_emu envrecon_eval EXPORT envreconTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS envrecon_image envrecon_bag envrecon_v4l2 LIBRARY DESTINATION ${ENVRECON_MODULE_DIR})
install(TARGETS envrecon RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY recon sim hw emu eval DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/envrecon FILES_MATCHING PATTERN "*.h")
install(EXPORT envreconTargets NAMESPACE envrecon:: DESTINATION ${ENVRECON_CMAKE_DIR})
configure_package_config_file(cmake/envreconConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/envreconConfig.cmake
                              INSTALL_DESTINATION ${ENVRECON_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/envreconConfigVersion.cmake VERSION ${PROJECT_VERSION}
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/envreconConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/envreconConfigVersion.cmake
        DESTINATION ${ENVRECON_CMAKE_DIR})

if(ENVRECON_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ENVRECON_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
if(ENVRECON_BUILD_FUZZERS)
  # The parsers the fuzz targets call (fuzz/) and their helpers.
  envrecon_fuzz_coverage(envrecon_recon "^base/" "^io/(ply|cloud_io|recon_files|scan3dtk)" "^data/" "^calib/(tsai|range_calib)")
  envrecon_fuzz_coverage(envrecon_sim "^scene_io")
  envrecon_fuzz_coverage(envrecon_hw "^(lms2xx|cola|tmcl|ptu|capture|rig_file)")
  envrecon_fuzz_coverage(envrecon_eval "^(settings|sweep)\\.cpp")
  add_subdirectory(fuzz)
endif()
