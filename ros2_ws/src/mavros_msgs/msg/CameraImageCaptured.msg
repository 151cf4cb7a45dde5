# CameraImageCaptured: a camera capture event with its position and attitude (CAMERA_IMAGE_CAPTURED).
# Wire-compatible with MAVROS's mavros_msgs/msg/CameraImageCaptured (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

geometry_msgs/Quaternion orientation
geographic_msgs/GeoPoint geo
float32 relative_alt
int32 image_index
int8 capture_result
string file_url
