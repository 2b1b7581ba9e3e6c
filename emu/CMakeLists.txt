# emu: the device emulators (the real wire protocols on ptys and TCP,
# answering from the simulator) and the simulated camera. A target of its
# own above hw and sim, so the drivers (envrecon_hw) never link sim.
envrecon_library(envrecon_emu SOURCES emulators.cpp serve.cpp acquisition.cpp DEPS envrecon_hw envrecon_sim)
