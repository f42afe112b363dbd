# A Gazebo-like simulator: low noise, no navigation failures, 2.4x real time (the paper's Gazebo).
kind: sim
name: sim
real_time_factor: 2.4
localisation_noise: 0.01      # m, std of the estimated position error
localisation_yaw_noise: 0.005 # rad
stop_noise: 0.01              # m, std of the stopping error around the goal
nav_failure_prob: 0.0
planning_s: 2.0               # robot-clock s per move
speed_mps: 0.25               # m/s along the path
settle_s: 4.0                 # s to stop, settle and scan
time_jitter: 0.0
refused_move_s: null          # robot-clock s of a refused move (blocked / off the field); null: planning_s + settle_s
lidar:
  beams: 360
  fov_deg: 360.0
  range_min: 0.15
  range_max: 12.0
  range_noise: 0.005          # fraction of distance
  dropout: 0.0
  mount_x: 0.15
  mount_y: 0.0
  mount_yaw: 1.5707963267948966
