# LogData: one chunk of an onboard log (LOG_DATA).
# Wire-compatible with MAVROS's mavros_msgs/msg/LogData (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint16 id
uint32 offset
uint8[] data
