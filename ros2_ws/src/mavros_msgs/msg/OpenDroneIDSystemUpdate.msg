# OpenDroneIDSystemUpdate: Remote ID: an update of the operator position (OPEN_DRONE_ID_SYSTEM_UPDATE).
# Wire-compatible with MAVROS's mavros_msgs/msg/OpenDroneIDSystemUpdate (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header
int32 operator_latitude
int32 operator_longitude
float32 operator_altitude_geo
