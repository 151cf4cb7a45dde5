# HilControls: control outputs for hardware-in-the-loop simulation (HIL_CONTROLS).
# Wire-compatible with MAVROS's mavros_msgs/msg/HilControls (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header
float32 roll_ailerons
float32 pitch_elevator
float32 yaw_rudder
float32 throttle
float32 aux1
float32 aux2
float32 aux3
float32 aux4
uint8 mode
uint8 nav_mode
