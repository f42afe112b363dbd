# Any ROS map_server map (YAML + PGM/PNG): set arena.map_yaml=/path/to/map.yaml on the command line.
# Bounds and obstacles come from the map; there are no zones. Every other key is ArenaParams' default.
name: rosmap
map_yaml: ???
# The map's frame is the field frame shifted by map_offset [x, y] (m). null: the inner corner of the map's
# perimeter wall (the lower-left corner of its free interior) becomes the origin, the field frame's definition;
# for the RoboRTS map of the ICRA 2019 field (a two-pixel wall) that is a shift of 0.10 m, as backend.map_offset.
map_offset: null
# The decision grid: cells from the field's corner (grid_align: lower_left); grid_slack: a field up to 0.1 cell
# short still gets the cell, so the RoboRTS map, whose free pixels span 7.95 x 4.95 m, keeps the field's 8 x 5
# grid. grid_origin [x, y] (m, lower-left corner of cell (0, 0)) and grid_shape [n_rows, n_cols] fix it instead.
grid_align: lower_left
grid_slack: 0.1
