# A Gazebo-like simulator: low noise, no navigation failures, 2.4x real time (the paper's Gazebo). Every key and
# its default is a field of sim2real.robots.sim.SimParams (docs/guide/arena.md); override any as backend.<key>=...
defaults:
  - /schema/backend/sim@_here_
  - _self_

name: sim
lidar:
  range_noise: 0.005          # fraction of distance (a clean simulated LiDAR)
