# hw: device protocols (pure codecs), transports, drivers and the acquisition.
# It sees recon only; the emulators, which answer from the simulator, are emu/.
envrecon_library(envrecon_hw
  SOURCES lms2xx_frame.cpp lms2xx.cpp cola.cpp tmcl.cpp ptu.cpp capture.cpp transport.cpp drivers.cpp acquire.cpp acquire_rig.cpp
          rig_file.cpp
  DEPS envrecon_recon
  PRIVATE_DEPS opencv_core opencv_imgproc yaml-cpp)

# OpenCV's videoio (V4L2 webcams) in a module of its own, loaded when a
# webcam is opened (its ffmpeg and GStreamer took 0.2 s of every start).
envrecon_module(envrecon_v4l2 SOURCES v4l2_module.cpp DEPS opencv_core opencv_imgproc opencv_videoio)
add_dependencies(envrecon_hw envrecon_v4l2)
set_source_files_properties(acquire.cpp PROPERTIES COMPILE_DEFINITIONS "ENVRECON_V4L2_MODULE=\"$<TARGET_FILE:envrecon_v4l2>\"")
