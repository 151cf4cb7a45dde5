# ManualControl: stick and button state (MANUAL_CONTROL).
# Wire-compatible with MAVROS's mavros_msgs/msg/ManualControl (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header
float32 x
float32 y
float32 z
float32 r
uint16 buttons

uint16 buttons2
uint8 enabled_extensions
float32 s
float32 t
float32 aux1
float32 aux2
float32 aux3
float32 aux4
float32 aux5
float32 aux6
