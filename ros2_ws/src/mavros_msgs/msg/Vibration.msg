# Vibration: vibration levels and accelerometer clipping (VIBRATION).
# Wire-compatible with MAVROS's mavros_msgs/msg/Vibration (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

geometry_msgs/Vector3 vibration
float32[3] clipping
