# @package backend.gap
# The navigation stack misbehaves, nothing else: the strong preset's extra failed moves and its speed and
# timing errors (they change the minutes and the moves that fail, not what the LiDAR sees).
# Stds are of values drawn once per backend.gap.seed; rates act per scan, beam or move.
name: strong_navigation
nav_failure_prob: 0.1  # extra failed moves
speed_error: 0.15      # std of the relative speed error
planning_spread: 0.5   # log-normal sigma per move
travel_spread: 0.3     # log-normal sigma per move
