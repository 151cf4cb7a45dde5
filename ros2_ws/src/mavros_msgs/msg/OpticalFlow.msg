# OpticalFlow: an optical-flow sensor reading (OPTICAL_FLOW).
# Wire-compatible with MAVROS's mavros_msgs/msg/OpticalFlow (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

geometry_msgs/Vector3 flow
geometry_msgs/Vector3 flow_comp_m
uint8 quality
float32 ground_distance
geometry_msgs/Vector3 flow_rate
