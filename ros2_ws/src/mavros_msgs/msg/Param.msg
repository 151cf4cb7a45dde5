# Param: one FCU parameter and its place in the list (superseded by ParamEvent).
# Wire-compatible with MAVROS's mavros_msgs/msg/Param (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

string param_id
mavros_msgs/ParamValue value

uint16 param_index
uint16 param_count
