# ESCStatusItem: the live ESC readings of one motor.
# Wire-compatible with MAVROS's mavros_msgs/msg/ESCStatusItem (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

int32 rpm
float32 voltage
float32 current
