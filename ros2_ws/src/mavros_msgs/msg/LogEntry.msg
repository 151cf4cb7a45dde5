# LogEntry: one onboard log in the list (LOG_ENTRY).
# Wire-compatible with MAVROS's mavros_msgs/msg/LogEntry (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint16 id
uint16 num_logs
uint16 last_log_num
builtin_interfaces/Time time_utc
uint32 size
