# HomePosition: the home position, geodetic and local (HOME_POSITION).
# Wire-compatible with MAVROS's mavros_msgs/msg/HomePosition (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

geographic_msgs/GeoPoint geo

geometry_msgs/Point position
geometry_msgs/Quaternion orientation
geometry_msgs/Vector3 approach
