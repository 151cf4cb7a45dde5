# WaypointList: the current mission and its active item.
# Wire-compatible with MAVROS's mavros_msgs/msg/WaypointList (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint16 current_seq
mavros_msgs/Waypoint[] waypoints
