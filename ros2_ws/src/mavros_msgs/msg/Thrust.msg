# Thrust: a collective thrust setpoint, sent with an attitude setpoint.
# Wire-compatible with MAVROS's mavros_msgs/msg/Thrust (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

float32 thrust
