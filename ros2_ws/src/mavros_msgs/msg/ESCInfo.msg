# ESCInfo: the ESC information of every motor (ESC_INFO).
# Wire-compatible with MAVROS's mavros_msgs/msg/ESCInfo (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint16 counter
uint8 count
uint8 connection_type
uint8 info
mavros_msgs/ESCInfoItem[] esc_info
