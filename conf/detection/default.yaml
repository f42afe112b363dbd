# LiDAR enemy detection (paper section III-E; obstacle_detector's segment-to-circle rule), metres. Every key and
# its default is a field of sim2real.sensing.detection.DetectionParams; override any as detection.<key>=<value>.
defaults:
  - /schema/detection/default@_here_
  - _self_
