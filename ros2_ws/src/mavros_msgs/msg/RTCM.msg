# RTCM: RTCM correction data for the FCU (GPS_RTCM_DATA).
# Wire-compatible with MAVROS's mavros_msgs/msg/RTCM (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header
uint8[] data
