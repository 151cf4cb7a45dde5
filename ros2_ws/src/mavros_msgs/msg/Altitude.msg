# Altitude: the altitudes the FCU knows, by reference (MAVLink ALTITUDE).
# Wire-compatible with MAVROS's mavros_msgs/msg/Altitude (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

float32 monotonic
float32 amsl
float32 local
float32 relative
float32 terrain
float32 bottom_clearance
