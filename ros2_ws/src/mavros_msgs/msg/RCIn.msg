# RCIn: raw RC input channels (RC_CHANNELS / RC_CHANNELS_RAW).
# Wire-compatible with MAVROS's mavros_msgs/msg/RCIn (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header
uint8 rssi
uint16[] channels
