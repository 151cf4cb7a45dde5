# OpenDroneIDOperatorID: Remote ID: the operator identity (OPEN_DRONE_ID_OPERATOR_ID).
# Wire-compatible with MAVROS's mavros_msgs/msg/OpenDroneIDOperatorID (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint8 ID_TYPE_CAA=0

std_msgs/Header header
string id_or_mac
uint8 operator_id_type
string operator_id
