# CamIMUStamp: the time and sequence number of a camera trigger, for camera-IMU synchronisation.
# Wire-compatible with MAVROS's mavros_msgs/msg/CamIMUStamp (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

builtin_interfaces/Time frame_stamp
int32 frame_seq_id
