# HilActuatorControls: actuator outputs for hardware-in-the-loop simulation (HIL_ACTUATOR_CONTROLS).
# Wire-compatible with MAVROS's mavros_msgs/msg/HilActuatorControls (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header
float32[16] controls
uint8 mode
uint64 flags
