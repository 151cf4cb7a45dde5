# WheelOdomStamped: wheel distances or speeds of a wheeled vehicle (WHEEL_DISTANCE).
# Wire-compatible with MAVROS's mavros_msgs/msg/WheelOdomStamped (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header
float64[] data
