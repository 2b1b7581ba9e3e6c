# The scanner's range noise by its angular resolution by the tilt step:
# planes found, dimension error, points discarded and time, three seeds.
# 3 x 2 x 2 x 3 = 36 cells over 12 simulations... each simulation is shared
# by no other cell here (every axis is a simulation setting).
envrecon_sweep: 1
name: noise_resolution_tilt
set:
  camera.enabled: false
axes:
  laser.noise_sigma_mm: [5, 10, 20]
  laser.resolution_deg: [0.5, 1.0]
zip:
  - tilt.steps: [1000, 500]
    tilt.step_deg: [0.09, 0.18]
seeds: 3
metrics: [planes.correct, planes.mean_dimension_error_m, planes.discarded_fraction, times_s.cell]
time_limit_s: 900
