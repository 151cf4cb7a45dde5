# RCOut: raw servo outputs (SERVO_OUTPUT_RAW).
# Wire-compatible with MAVROS's mavros_msgs/msg/RCOut (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header
uint16[] channels
