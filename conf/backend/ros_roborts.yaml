# A DJI RoboMaster AI robot running RoboRTS (ROS 1) behind rosbridge_server (backend=ros_roborts). The ROS 1
# preset with these changes:
defaults:
  - ros
  - _self_

name: ros_roborts
navigation: roborts
action_name: /global_planner_node_action
action_type: roborts_msgs/GlobalPlannerAction
goal_field: goal
local_planner_action: /local_planner_node_action   # each global feedback path is forwarded here
pose_type: geometry_msgs/PoseStamped        # RoboRTS localization publishes PoseStamped
