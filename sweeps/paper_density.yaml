# Table I at the paper's density beside ours. The paper's corridor had
# 32,400 scene points from its two stations; at 1 deg beams (181 a line) and
# 90 tilt steps of 1 deg a station gives 16,290 beams, about 32,400 returns
# for the two. Our default is 0.5 deg beams and 1000 steps of 0.09 deg (the
# paper's own sweep): 722,000 beams. Three seeds each; no photographs (Table
# I is geometry).
envrecon_sweep: 1
name: paper_density
set:
  camera.enabled: false
zip:
  - laser.resolution_deg: [1.0, 0.5]
    tilt.steps: [90, 1000]
    tilt.step_deg: [1.0, 0.09]
seeds: 3
metrics: [table_i.scene_points, table_i.initial_planes, table_i.vicinity_planes, table_i.occupation_planes,
          table_i.final_planes, table_i.final_discarded_fraction, planes.correct, planes.mean_dimension_error_m]
