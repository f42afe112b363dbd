# Any ROS map_server map (YAML + PGM/PNG): set arena.map_yaml=/path/to/map.yaml on the command line.
# Bounds and obstacles come from the map, in the map frame; there are no zones.
name: rosmap
size: [8.0, 5.0]   # ignored when map_yaml is set
cell_size: 1.0
map_yaml: ???
robot_size: [0.60, 0.45]
enemy_size: [0.60, 0.45]
obstacles: {}
zones: {}
