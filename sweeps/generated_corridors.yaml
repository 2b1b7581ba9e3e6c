# Generated corridors (envrecon scene generate: doors, pillars and clutter)
# over eight scene seeds, against the region growth's angle
# segment.grow_angle_deg: a reconstruction setting, so each corridor is
# simulated once and reconstructed three times (24 cells, 8 simulations).
envrecon_sweep: 1
name: generated_corridors
scenes:
  - generate: {doors: 3, pillars: 2, clutter: 2}
    seeds: {from: 1, to: 8}
set:
  camera.enabled: false
axes:
  segment.grow_angle_deg: [4, 8, 16]
metrics: [planes.correct, planes.true_planes_scored, planes.free_form_on_planes_fraction, planes.discarded_fraction]
time_limit_s: 900
