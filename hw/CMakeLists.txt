# hw: device protocols (pure codecs), later transports, drivers and emulators.
envrecon_library(envrecon_hw SOURCES lms2xx_frame.cpp DEPS envrecon_recon)
