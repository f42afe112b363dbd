# One enemy robot (a box of the robot's size) in the blue supply zone, hidden from the start (0.5, 0.5) by O1.
# The nearest cell that sees it is 3 moves from the start; the oracle's optimum is 8 of 10
# (checked by tests/test_cases.py). Every other key is sim2real.world.case.Case's default; target (null) is the
# number of enemies: reward when exactly one is detected.
name: 1v1
enemies:                   # [x m, y m, yaw deg]
  - [4.5, 1.0, 90.0]
