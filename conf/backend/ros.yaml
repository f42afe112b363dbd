# A real robot (or Gazebo) behind rosbridge_server, ROS 1 move_base + amcl (backend=ros). Every key and its
# default is a field of sim2real.robots.ros.params.RosParams (docs/guide/robot.md), e.g. backend.host=192.168.1.10
# backend.port=9090. Field (arena) frame + backend.map_offset = map frame.
defaults:
  - /schema/backend/ros@_here_
  - _self_

name: ros
