# A ROS 2 robot (or Gazebo) running Nav2 behind rosbridge_server 2.x (backend=ros_nav2). Run rosbridge with
# send_action_goals_in_new_thread:=true so cancels take effect early. The ROS 1 preset with these changes:
defaults:
  - ros
  - _self_

name: ros_nav2
navigation: nav2
action_name: /navigate_to_pose
action_type: nav2_msgs/action/NavigateToPose
goal_field: pose
pose_type: geometry_msgs/msg/PoseWithCovarianceStamped   # nav2 amcl
scan_type: sensor_msgs/msg/LaserScan
