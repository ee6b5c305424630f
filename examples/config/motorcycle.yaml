%YAML:1.0
---
# A config for the bundled Middlebury motorcycle scene: an indoor scene 2-5 m deep, seen by a
# camera with a 0.19 m baseline. A small ground robot (0.2 m wide) that must keep 3 m free.
corridor:
  decision_distance_m: 3.0   # m
  radius_m: 0.1              # m
  near_distance_m: 1.5       # m; corridors must be observed from 1.5 m to tau (half of tau; a 0.1 m corridor fits from 0.14 m)
selection:
  target_distance_m: 3.0     # m
stages:
  sky:
    enabled: 0               # indoors: no sky; the rule would turn the bright floor into "infinitely far"
vehicle:
  max_speed_mps: 1.0         # m/s; a slow ground robot
  max_acceleration_mps2: 1.0
  latency_s: 0.1
