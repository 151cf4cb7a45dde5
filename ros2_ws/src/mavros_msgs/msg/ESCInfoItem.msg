# ESCInfoItem: the ESC information of one motor.
# Wire-compatible with MAVROS's mavros_msgs/msg/ESCInfoItem (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint16 failure_flags
uint32 error_count
int32 temperature
