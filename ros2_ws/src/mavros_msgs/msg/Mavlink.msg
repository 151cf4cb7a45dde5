# Mavlink: one raw MAVLink frame, as carried between a MAVLink router and its endpoints.
# Wire-compatible with MAVROS's mavros_msgs/msg/Mavlink (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint8 FRAMING_OK=1
uint8 FRAMING_BAD_CRC=2
uint8 FRAMING_BAD_SIGNATURE=3

uint8 MAVLINK_V10=254
uint8 MAVLINK_V20=253

std_msgs/Header header
uint8 framing_status

uint8 magic
uint8 len
uint8 incompat_flags
uint8 compat_flags
uint8 seq
uint8 sysid
uint8 compid
uint32 msgid
uint16 checksum
uint64[<=33] payload64
uint8[<=13] signature
