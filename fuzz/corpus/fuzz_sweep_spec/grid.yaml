envrecon_sweep: 1
name: tiny
set:
  camera.enabled: false
  tilt.steps: 120
  tilt.step_deg: 0.75
axes:
  laser.noise_sigma_mm: [5, 20]
  segment.grow_angle_deg: [6, 10]
seeds: 2
