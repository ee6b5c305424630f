%YAML:1.0
---
# depthavoid configuration: every field, with its unit.
corridor:
  model: "safe"  # safe (free means seen) or paper (eq. 10, no observation check)
  radius_m: 1.5  # m; r: vehicle half-size plus safety margin
  decision_distance_m: 30.0  # m; tau: an obstacle at or nearer than this blocks
  near_distance_m: 5.0  # m; z_near: corridors must be observed from here to tau
  max_unseen_fraction: 0.050000000000000003  # 0..1; largest unseen share of a depth slice
  allow_outside_image: 0  # 0/1; may a corridor leave the image (as unseen)
vehicle:
  max_speed_mps: 5.0  # m/s; speed flown toward a target
  max_acceleration_mps2: 2.0  # m/s^2; acceleration limit
  latency_s: 0.10000000000000001  # s; image to reaction
mount:
  R_vehicle_cam: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]  # row-major 3x3; eq. 18 p_vehicle = R p_cam + t
  t_vehicle_cam: [0.0, 0.0, 0.0]  # m
stages:
  speck:
    enabled: 1  # 0/1; paper 3.3.1
    max_difference: 32  # raw d units (16 = 1 px); similar when |dd| < this
    min_segment_size: 100  # px; smaller segments become invalid
    connectivity: 8  # 4 or 8 neighbours (paper: 8)
  sky:
    enabled: 1  # 0/1; paper 3.3.2
    rule: "edge_bounded"  # paper (eq. 7, texture along rows) or edge_bounded (2-D, top-connected)
    texture_threshold: 4  # gray levels; |g(x,y)-g(x-1,y)| < this
    brightness_threshold: 150  # gray levels; g(x,y) > this
    require_top_connected: 0  # 0/1; keep only regions touching row 0
  tracker:
    enabled: 1  # 0/1; track the previous target by optical flow
    window_px: 21  # px; Lucas-Kanade window
    pyramid_levels: 3  # image pyramid levels
    max_iterations: 30  # per level
    epsilon_px: 0.01  # px; convergence
    max_forward_backward_error_px: 1.0  # px; <= 0: off
  near_field:
    enabled: 1  # 0/1; remember near obstacles across frames (needs Frame::pose)
    range_m: 10.0  # m; obstacle points within this distance are remembered
    max_age_s: 20.0  # s; older points are forgotten
    cell_size_m: 0.20000000000000001  # m; one point per image cell no wider than this
    capacity: 8192  # points remembered at most
unseen_columns:
  left: 0  # px; left columns the matcher cannot match
  right: 0  # px; right columns the matcher cannot match
selection:
  target_distance_m: 30.0  # m; depth of the target on the chosen ray, <= tau
  pyramid_top_level: 5  # n: levels 0..n, top cells of 2^n px
  quadtree:
    max_level: 5  # pyramid level where the dark-region search starts
    min_level: 2  # finest level searched
  ring:
    step1_spacing_px: 2  # px; d1
    step2_spacing_px: 4  # px; d2
    step1_radius_px: 5.0  # px; r1
    step2_radius_px: 19.0  # px; r2
  cost:
    distance_per_m: 0.0  # 1/m; c_z
    azimuth_per_rad: 1.0  # 1/rad; c_x (heading)
    elevation_per_rad: 1.0  # 1/rad; c_y (altitude)
    distance_cap_m: 100.0  # m; cap on Z in the cost
  budget:
    max_corridor_tests: 2000  # per frame; 0: no limit
    max_selection_us: 0.0  # us of wall clock for the decision steps; 0: no limit
  test_all_candidates: 0  # 0/1; diagnostics
  turn_to_goal_behind: 1  # 0/1; hover and yaw toward a near goal abeam or behind
frames:
  max_gap_s: 1.0  # s; a longer gap between frames resets tracking
  max_age_s: 0.5  # s; an older frame (Frame::now_s - timestamp_s) is stale: hover
matcher:
  algorithm: "sgbm"  # sgbm or bm
  nearest_distance_m: 0.0  # m; 0: numDisparities = width/8
  num_disparities: 0  # px, multiple of 16; 0: derived
  min_disparity: 0  # px
  block_size: 0  # px, odd; 0: derived from the width
  p1: 0  # SGBM; 0: 8*block^2
  p2: 0  # SGBM; 0: 32*block^2
  disp12_max_diff: 1  # px; -1: off
  pre_filter_cap: 31
  uniqueness_ratio: 10  # %
  speckle_window_size: 0  # px; 0: OpenCV's own filter off
  speckle_range: 2
  sgbm_full_dp: 0  # 0/1; SGBM MODE_HH
  bm_texture_threshold: 10  # BM only
  min_texture: 0.0  # gray levels; 0: off; weaker block texture becomes invalid
  lr_max_difference_px: 0.0  # px; left-right check after matching (<= 0: off)
