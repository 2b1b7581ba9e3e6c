envrecon_rig: 1
scanner: {protocol: lms2xx, port: /dev/ttyUSB0, baud: 500000}
tilt: {port: /dev/ttyUSB1, baud: 9600, address: 1, microsteps_per_step: 16, max_speed: 20000,
       max_accel: 5000, reference_search: true, reference_deg: 0}
ptu: {port: /dev/ttyUSB2, baud: 9600}     # optional, with camera
camera: {device: /dev/video0}             # or "emulated"; optional
timeout_scale: 1.0                        # the drivers' timeouts times the devices' documented ones
stations:
  - {name: s0, position: [0.5, 0, 0], yaw_deg: 0}
  - {name: s1, position: [4.5, 0, 0]}
settings: {tilt.steps: 1000, tilt.step_deg: 0.09, laser.resolution_deg: 0.5}
# emulation: {scene: scenes/cartif_corridor.yaml, seed: 1}   # written by emulate
