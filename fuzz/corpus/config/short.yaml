corridor:
  decision_distance_m: 20
  radius_m: 1.0
  model: paper
stages:
  speck:
    min_segment_size: 50
    connectivity: 4
selection:
  target_distance_m: 20
  ring: {step1_spacing_px: 3, step2_radius_px: 24}
matcher:
  algorithm: "bm"
mount:
  R_vehicle_cam: [1, 0, 0, 0, 1, 0, 0, 0, 1]
