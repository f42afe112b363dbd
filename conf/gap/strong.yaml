# @package backend.gap
# A field set up in a hurry, an uncalibrated robot and people around: decimetres, several degrees, boxes the
# map does not know and one map obstacle that is not there.
name: strong
obstacle_shift_m: 0.15
obstacle_rotation_deg: 5.0
field_scale: 0.01
extra_boxes: 2
missing_obstacles: 1
lidar_offset_m: 0.03
lidar_yaw_deg: 1.0
range_bias_m: 0.03
range_noise: 0.01
dropout: 0.05
clutter_rate: 0.3
enemy_shift_m: 0.3
enemy_rotation_deg: 30.0
localisation_bias_m: 0.08
localisation_yaw_bias_deg: 0.7
localisation_drift_m: 0.02
nav_failure_prob: 0.1
speed_error: 0.15
planning_spread: 0.5
travel_spread: 0.3
