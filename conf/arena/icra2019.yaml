# The ICRA 2019 RoboMaster AI Challenge field (the paper's 5 m x 8 m map), frame F:
# origin at the inner corner of the perimeter wall, x along the 8 m side, y up, metres.
# Obstacles and zones: [x_min, y_min, x_max, y_max]. Source: ../shared/notes/arena.md (RoboRTS map and the
# community 2-D simulator agree within 0.05 m). The RoboRTS map frame is this frame shifted by (0.10, 0.10).
name: icra2019
size: [8.0, 5.0]
# Decision grid: 1.0 m cells give an 8 x 5 grid aligned with the 1 m zones. One move is then 1 m, which on the
# real-robot time model (backend=twin: 2 s planning + 1 m at 0.25 m/s + 4 s settle and scan) is the paper's
# ~10 s per iteration.
cell_size: 1.0
# When set, obstacles and bounds come from this ROS map_server YAML instead of the lists below.
map_yaml: null
map_offset: [0.0, 0.0]     # with map_yaml: the map frame is the field frame shifted by this, metres
# Grid placement: null derives it from the field (whole cells that fit, placed by grid_align: centre or
# lower_left); grid_origin [x, y] (m, lower-left corner of cell (0, 0)) and grid_shape [n_rows, n_cols] fix it.
grid_origin: null
grid_shape: null
grid_align: centre
grid_slack: 0.0            # a field up to this fraction of a cell short still gets the cell
robot_size: [0.60, 0.45]   # footprint length (along x at yaw 0) x width, metres
enemy_size: [0.60, 0.45]   # enemy robots (the paper used boxes of the robot's size)
obstacles:
  O1: [3.25, 0.00, 3.50, 1.00]
  O2: [5.80, 1.00, 6.80, 1.25]
  O3: [1.40, 1.40, 1.65, 2.40]
  O4: [3.50, 2.375, 4.50, 2.625]
  O5: [6.35, 2.60, 6.60, 3.60]
  O6: [1.20, 3.75, 2.20, 4.00]
  O7: [4.50, 4.00, 4.75, 5.00]
zones:
  red_start_a: [7.0, 0.0, 8.0, 1.0]
  red_start_b: [0.0, 0.0, 1.0, 1.0]
  blue_start_a: [0.0, 4.0, 1.0, 5.0]
  blue_start_b: [7.0, 4.0, 8.0, 5.0]
  red_defence_buff: [5.8, 1.25, 6.8, 2.25]
  blue_defence_buff: [1.2, 2.75, 2.2, 3.75]
  red_supply: [3.5, 4.0, 4.5, 5.0]
  blue_supply: [3.5, 0.0, 4.5, 1.0]
