# LiDAR enemy detection (paper section III-E; obstacle_detector's segment-to-circle rule). Metres.
min_points: 3
gap_base: 0.10
gap_factor: 3.0
radius_factor: 0.577
half_depth: 0.26         # m behind a flat face (enemy box half depth 0.225-0.30)
max_radius: 0.55
obstacle_margin: 0.15
wall_margin: 0.15
merge_distance: 0.45
