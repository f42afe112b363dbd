# Any ROS map_server map (YAML + PGM/PNG): set arena.map_yaml=/path/to/map.yaml on the command line.
# Bounds and obstacles come from the map; there are no zones. The defaults below suit the RoboRTS map of the
# ICRA 2019 field (RoboMaster/RoboRTS roborts_bringup/maps/icra2019.yaml); for another field set them to its own.
name: rosmap
size: [8.0, 5.0]   # ignored when map_yaml is set
cell_size: 1.0
map_yaml: ???
# The map's frame is the field frame shifted by this (m): the RoboRTS map has a two-pixel (0.10 m) perimeter wall,
# as backend.map_offset of the ROS backends. The map is moved back by it, so cases keep their field coordinates.
map_offset: [0.10, 0.10]
# The decision grid, placed explicitly: the map decodes to 7.95 x 4.95 m (its free pixels), which as whole 1 m
# cells would be 7 x 4; the field's 8 x 5 grid of the icra2019 arena starts at the field's corner.
grid_origin: [0.0, 0.0]   # m, field frame: lower-left corner of cell (0, 0); null = placed by grid_align
grid_shape: [5, 8]        # [n_rows, n_cols]; null = as many whole cells as fit
grid_align: centre        # without grid_origin: centre (in the field) or lower_left
robot_size: [0.60, 0.45]
enemy_size: [0.60, 0.45]
obstacles: {}
zones: {}
