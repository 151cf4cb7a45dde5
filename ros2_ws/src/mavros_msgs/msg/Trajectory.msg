# Trajectory: a trajectory of waypoints or Bezier control points (TRAJECTORY_REPRESENTATION_*).
# Wire-compatible with MAVROS's mavros_msgs/msg/Trajectory (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint8 type
uint8 MAV_TRAJECTORY_REPRESENTATION_WAYPOINTS=0
uint8 MAV_TRAJECTORY_REPRESENTATION_BEZIER=1

mavros_msgs/PositionTarget point_1
mavros_msgs/PositionTarget point_2
mavros_msgs/PositionTarget point_3
mavros_msgs/PositionTarget point_4
mavros_msgs/PositionTarget point_5

uint8[5] point_valid
uint16[5] command

float32[5] time_horizon
