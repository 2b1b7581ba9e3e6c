# Generated corridors (envrecon scene generate: doors, pillars and clutter)
# over eight scene seeds, against the growth graph's neighbour count
# segment.knn: a reconstruction setting, so each corridor is simulated once
# and reconstructed three times.
envrecon_sweep: 1
name: generated_corridors
scenes:
  - generate: {doors: 3, pillars: 2, clutter: 2}
    seeds: {from: 1, to: 8}
set:
  camera.enabled: false
axes:
  segment.knn: [8, 12, 16]
metrics: [planes.correct, planes.true_planes_scored, planes.free_form_on_planes_fraction, planes.discarded_fraction]
time_limit_s: 900
