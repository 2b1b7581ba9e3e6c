envrecon_sweep: 1
name: z
scenes:
  - embedded
  - {generate: {doors: 2, pillars: 1}, seeds: {from: 1, to: 2}}
set: {camera.enabled: false}
axes:
  laser.resolution_deg: {from: 0.5, to: 1.0, count: 2}
zip:
  - {tilt.steps: [90, 180], tilt.step_deg: [1.0, 0.5]}
seeds: [1, 4]
stages: [simulate, reconstruct, evaluate]
metrics: [planes.correct]
time_limit_s: 60
slurm: {max_tasks: 4}
