# hw: device protocols (pure codecs), later transports, drivers and emulators.
envrecon_library(envrecon_hw
  SOURCES lms2xx_frame.cpp lms2xx.cpp cola.cpp tmcl.cpp ptu.cpp capture.cpp transport.cpp drivers.cpp acquire.cpp
  DEPS envrecon_recon
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_videoio)

# The emulators answer from the simulator: a library of their own, so the
# drivers (envrecon_hw) never link sim.
envrecon_library(envrecon_hw_emu SOURCES emulators.cpp DEPS envrecon_hw envrecon_sim)
