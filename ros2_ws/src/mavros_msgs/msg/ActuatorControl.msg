# ActuatorControl: direct actuator control values for one output group (SET_ACTUATOR_CONTROL_TARGET).
# Wire-compatible with MAVROS's mavros_msgs/msg/ActuatorControl (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint8 PX4_MIX_FLIGHT_CONTROL=0
uint8 PX4_MIX_FLIGHT_CONTROL_VTOL_ALT=1
uint8 PX4_MIX_PAYLOAD=2
uint8 PX4_MIX_MANUAL_PASSTHROUGH=3

std_msgs/Header header
uint8 group_mix
float32[8] controls
