# ESCStatus: the live ESC readings of every motor (ESC_STATUS).
# Wire-compatible with MAVROS's mavros_msgs/msg/ESCStatus (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

mavros_msgs/ESCStatusItem[] esc_status
