# OpticalFlowRad: integrated optical flow in radians (OPTICAL_FLOW_RAD).
# Wire-compatible with MAVROS's mavros_msgs/msg/OpticalFlowRad (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint32 integration_time_us
float32 integrated_x
float32 integrated_y
float32 integrated_xgyro
float32 integrated_ygyro
float32 integrated_zgyro
int16 temperature
uint8 quality
uint32 time_delta_distance_us
float32 distance
