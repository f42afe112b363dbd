# @package backend.gap
# A carefully built field and a calibrated robot: centimetres and a degree or two off the map.
# Stds are of values drawn once per backend.gap.seed; rates act per scan, beam or move.
name: mild
obstacle_shift_m: 0.05        # m, std per obstacle along x and y
obstacle_rotation_deg: 2.0    # deg, std per obstacle
field_scale: 0.005            # std of the relative scale error (0.5 %)
lidar_offset_m: 0.01          # m, std of the mount position error
lidar_yaw_deg: 0.3            # deg, std of the mount yaw error
range_bias_m: 0.01            # m, std of the fixed range offset
range_noise: 0.005            # extra per-beam noise, fraction of distance
dropout: 0.02                 # extra beam dropout probability
clutter_rate: 0.1             # clutter blobs per scan
enemy_shift_m: 0.10           # m, std per enemy
enemy_rotation_deg: 10.0      # deg, std per enemy
localisation_bias_m: 0.03     # m, std of the fixed localisation error
localisation_yaw_bias_deg: 0.3
localisation_drift_m: 0.005    # m per move, random walk restarting each episode
nav_failure_prob: 0.03        # extra failed moves
speed_error: 0.05             # std of the relative speed error
planning_spread: 0.2          # log-normal sigma per move
travel_spread: 0.1
