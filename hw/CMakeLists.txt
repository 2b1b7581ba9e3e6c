# hw: device protocols (pure codecs), later transports, drivers and emulators.
envrecon_library(envrecon_hw
  SOURCES lms2xx_frame.cpp lms2xx.cpp cola.cpp tmcl.cpp ptu.cpp capture.cpp
  DEPS envrecon_recon)
