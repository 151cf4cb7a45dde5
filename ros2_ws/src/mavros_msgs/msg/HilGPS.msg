# HilGPS: a simulated GPS fix for hardware-in-the-loop simulation (HIL_GPS).
# Wire-compatible with MAVROS's mavros_msgs/msg/HilGPS (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header
uint8 fix_type
geographic_msgs/GeoPoint geo
uint16 eph
uint16 epv
uint16 vel
int16 vn
int16 ve
int16 vd
uint16 cog
uint8 satellites_visible
