# @package backend.gap
# The map and the case are wrong, nothing else: the strong preset's obstacle and enemy errors, its two
# boxes the map does not know and its one missing map obstacle; a perfect LiDAR, localisation and navigation.
# Stds are of values drawn once per backend.gap.seed; rates act per scan, beam or move.
name: strong_map
obstacle_shift_m: 0.15      # m, std per obstacle along x and y
obstacle_rotation_deg: 5.0  # deg, std per obstacle
field_scale: 0.01           # std of the relative scale error
extra_boxes: 2              # boxes the map does not know
missing_obstacles: 1        # map obstacles that are not there
enemy_shift_m: 0.3          # m, std per enemy
enemy_rotation_deg: 30.0    # deg, std per enemy
