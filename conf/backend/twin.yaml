# A stand-in for the real robot: real-like localisation and LiDAR noise, occasional navigation failures,
# real time (factor 1.0), so the paper's sim-versus-real comparison runs without a robot.
kind: sim
name: twin
real_time_factor: 1.0
localisation_noise: 0.05      # m (AMCL on this field)
localisation_yaw_noise: 0.02  # rad (~1.1 deg; 0.1 m lateral error at 5 m)
stop_noise: 0.05              # m (goal tolerance 0.15 m)
nav_failure_prob: 0.05
planning_s: 2.0
speed_mps: 0.25
settle_s: 4.0
time_jitter: 0.15
refused_move_s: null          # robot-clock s of a refused move (blocked / off the field); null: planning_s + settle_s
lidar:
  beams: 360
  fov_deg: 360.0
  range_min: 0.15
  range_max: 12.0
  range_noise: 0.01           # RPLIDAR: under 1 % of distance
  dropout: 0.02
  mount_x: 0.15
  mount_y: 0.0
  mount_yaw: 1.5707963267948966
