laser:
  fov_deg: 100
  noise_sigma_mm: 3
tilt:
  steps: 200
  mode: continuous
mount:
  tilt_axis: [1, 0, 0]
segment:
  grow_angle_deg: 6
camera:
  enabled: false
