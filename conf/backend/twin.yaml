# A stand-in for the real robot: real-like localisation and LiDAR noise, occasional navigation failures,
# real time (factor 1.0), so the paper's sim-versus-real comparison runs without a robot. gap=mild|strong adds a
# reality gap (conf/gap). The simulator preset with these changes:
defaults:
  - sim
  - _self_

name: twin
real_time_factor: 1.0
localisation_noise: 0.05      # m (AMCL on this field)
localisation_yaw_noise: 0.02  # rad (~1.1 deg; 0.1 m lateral error at 5 m)
stop_noise: 0.05              # m (goal tolerance 0.15 m)
nav_failure_prob: 0.05
time_jitter: 0.15
lidar:
  range_noise: 0.01           # RPLIDAR: under 1 % of distance
  dropout: 0.02
