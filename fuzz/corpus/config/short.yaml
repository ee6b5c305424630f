decision_distance_m: 20
corridor_radius_m: 1.0
corridor_model: paper
speck:
  min_segment_size: 50
  connectivity: 4
ring: {step1_spacing_px: 3, step2_radius_px: 24}
matcher:
  algorithm: "bm"
R_vehicle_cam: [1, 0, 0, 0, 1, 0, 0, 0, 1]
