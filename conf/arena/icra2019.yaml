# The ICRA 2019 RoboMaster AI Challenge field (the paper's 5 m x 8 m map), frame F:
# origin at the inner corner of the perimeter wall, x along the 8 m side, y up, metres.
# Obstacles and zones: [x_min, y_min, x_max, y_max]. Source: ../shared/notes/arena.md (RoboRTS map and the
# community 2-D simulator agree within 0.05 m). The RoboRTS map frame is this frame shifted by (0.10, 0.10).
name: icra2019
# Every other key (size 8 x 5 m, 1.0 m cells: an 8 x 5 grid aligned with the 1 m zones, one move about 10 s on
# the real-robot time model; the 0.60 x 0.45 m robot and enemies) is sim2real.world.build.ArenaParams' default.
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
