# WaypointReached: a mission item that was reached (MISSION_ITEM_REACHED).
# Wire-compatible with MAVROS's mavros_msgs/msg/WaypointReached (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint16 wp_seq
