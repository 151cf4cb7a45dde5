# HilStateQuaternion: a simulated vehicle state for hardware-in-the-loop (HIL_STATE_QUATERNION).
# Wire-compatible with MAVROS's mavros_msgs/msg/HilStateQuaternion (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

geometry_msgs/Quaternion orientation
geometry_msgs/Vector3 angular_velocity
geometry_msgs/Vector3 linear_acceleration
geometry_msgs/Vector3 linear_velocity
geographic_msgs/GeoPoint geo
float32 ind_airspeed
float32 true_airspeed
