# OpenDroneIDSelfID: Remote ID: the operator's free-text description (OPEN_DRONE_ID_SELF_ID).
# Wire-compatible with MAVROS's mavros_msgs/msg/OpenDroneIDSelfID (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint8 DESC_TYPE_TEXT=0
uint8 DESC_TYPE_EMERGENCY=1
uint8 DESC_TYPE_EXTENDED_STATUS=2

std_msgs/Header header
string id_or_mac
uint8 description_type
string description
