# One enemy robot (a box of the robot's size) in the blue supply zone, hidden from the start by O1.
# The nearest cell that sees it is 3 moves from the start; the oracle's optimum is 8 of 10
# (checked by tests/test_cases.py).
name: 1v1
start: [0.5, 0.5]          # m, map frame: the red start zone at the origin corner
enemies:                   # [x m, y m, yaw deg]
  - [4.5, 1.0, 90.0]
target: 1                  # reward when exactly one enemy is detected
episode_length: 10         # iterations per episode, as in the paper
