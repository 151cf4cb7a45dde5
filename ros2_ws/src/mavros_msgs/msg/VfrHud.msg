# VfrHud: the figures shown on a HUD (VFR_HUD).
# Wire-compatible with MAVROS's mavros_msgs/msg/VfrHud (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header
float32 airspeed
float32 groundspeed
int16 heading
float32 throttle
float32 altitude
float32 climb
