# TimesyncStatus: the state of the MAVLink time synchronisation.
# Wire-compatible with MAVROS's mavros_msgs/msg/TimesyncStatus (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header
uint64 remote_timestamp_ns
int64 observed_offset_ns
int64 estimated_offset_ns
float32 round_trip_time_ms
