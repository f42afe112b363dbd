# @package backend.gap
# No reality gap: the simulated field is the nominal arena (the twin of today, row for row).
# Schema and meaning of every key: sim2real.robots.gap_params.GapParams (README: "The reality gap").
name: none
obstacle_shift_m: 0.0
obstacle_rotation_deg: 0.0
field_scale: 0.0
extra_boxes: 0
missing_obstacles: 0
map_yaml: null
lidar_offset_m: 0.0
lidar_yaw_deg: 0.0
range_bias_m: 0.0
range_noise: 0.0
dropout: 0.0
clutter_rate: 0.0
enemy_shift_m: 0.0
enemy_rotation_deg: 0.0
localisation_bias_m: 0.0
localisation_yaw_bias_deg: 0.0
localisation_drift_m: 0.0
nav_failure_prob: 0.0
speed_error: 0.0
planning_spread: 0.0
travel_spread: 0.0
