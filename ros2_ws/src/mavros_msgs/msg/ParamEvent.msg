# ParamEvent: an FCU parameter that was received or changed.
# Wire-compatible with MAVROS's mavros_msgs/msg/ParamEvent (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

string param_id
rcl_interfaces/ParameterValue value
uint16 param_index
uint16 param_count
