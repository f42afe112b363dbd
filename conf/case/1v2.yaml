# Two enemies: the 1v1 enemy in the blue supply zone plus one east of the centre obstacle O4 (the defaults of
# sim2real.world.case.Case: start (0.5, 0.5), 10 iterations, reward when exactly both are detected).
# Cells that see exactly one enemy exist (reward 0 there); the nearest cell seeing both is 3 moves from the
# start and the oracle's optimum is 8 of 10 (tests/test_cases.py checks both).
name: 1v2
