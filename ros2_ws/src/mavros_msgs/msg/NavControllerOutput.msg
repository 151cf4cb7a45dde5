# NavControllerOutput: the navigation controller's targets and errors (NAV_CONTROLLER_OUTPUT).
# Wire-compatible with MAVROS's mavros_msgs/msg/NavControllerOutput (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

float32 nav_roll
float32 nav_pitch
int16 nav_bearing
int16 target_bearing
uint16 wp_dist
float32 alt_error
float32 aspd_error
float32 xtrack_error
