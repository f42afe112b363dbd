# @package backend.gap
# The LiDAR is off, nothing else: the strong preset's mount error, range offset, extra noise and dropout
# and its clutter; the field is the map, localisation and navigation are perfect.
# Stds are of values drawn once per backend.gap.seed; rates act per scan, beam or move.
name: strong_sensing
lidar_offset_m: 0.03  # m, std of the mount position error
lidar_yaw_deg: 1.0    # deg, std of the mount yaw error
range_bias_m: 0.03    # m, std of the fixed range offset
range_noise: 0.01     # extra per-beam noise, fraction of distance
dropout: 0.05         # extra beam dropout probability
clutter_rate: 0.3     # clutter blobs per scan
