# A DJI RoboMaster AI robot running RoboRTS (ROS 1) behind rosbridge_server (backend=ros_roborts).
# Point it at the robot: backend.host=192.168.1.10 backend.port=9090. Field (arena) frame + map_offset = map frame.
kind: ros
name: ros_roborts
host: 127.0.0.1
port: 9090
navigation: roborts
action_name: /global_planner_node_action
action_type: roborts_msgs/GlobalPlannerAction
goal_field: goal
local_planner_action: /local_planner_node_action   # each global feedback path is forwarded here
local_planner_action_type: roborts_msgs/LocalPlannerAction
pose_topic: /amcl_pose
pose_type: geometry_msgs/PoseStamped        # RoboRTS localization publishes PoseStamped
scan_topic: /scan
scan_type: sensor_msgs/LaserScan
map_frame: map
map_offset: [0.10, 0.10]                    # m; the RoboRTS icra2019 map (two-pixel perimeter wall)
goal_yaw: fixed                             # fixed (the env's yaw, 0 = facing +x) | keep | travel
connect_timeout_s: 10.0
goal_timeout_s: 60.0                        # the stacks never time out on their own
reset_timeout_s: 180.0
cancel_timeout_s: 5.0
goal_retries: 0                             # extra attempts after an aborted or timed-out goal
reset_retries: 1
settle_s: 0.5                               # s at rest before a scan counts
scan_timeout_s: 5.0
pose_timeout_s: 5.0
min_valid_ranges: 0.1                       # fraction of valid beams below which a scan is rejected
reconnect_initial_s: 0.5
reconnect_factor: 2.0
reconnect_max_s: 10.0
reconnect_budget_s: 60.0                    # then RobotUnavailable: the run stops, resume= continues it
max_goal_distance_m: 1.5                    # one 1 m cell plus localisation error
refuse_blocked_cells: true
reset_tolerance_m: 0.2
lidar:                                      # RPLIDAR A2 on the RoboRTS mount (detection uses this)
  beams: 360
  fov_deg: 360.0
  range_min: 0.15
  range_max: 12.0
  range_noise: 0.01
  dropout: 0.0
  mount_x: 0.15
  mount_y: 0.0
  mount_yaw: 1.5707963267948966
