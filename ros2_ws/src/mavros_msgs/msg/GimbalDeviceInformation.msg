# GimbalDeviceInformation: a gimbal device's identity and limits (GIMBAL_DEVICE_INFORMATION).
# Wire-compatible with MAVROS's mavros_msgs/msg/GimbalDeviceInformation (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

string vendor_name
string model_name
string custom_name
uint32 firmware_version
uint32 hardware_version
uint64 uid

uint32 cap_flags
uint32 CAP_FLAGS_HAS_RETRACT=1
uint32 CAP_FLAGS_HAS_NEUTRAL=2
uint32 CAP_FLAGS_HAS_ROLL_AXIS=4
uint32 CAP_FLAGS_HAS_ROLL_FOLLOW=8
uint32 CAP_FLAGS_HAS_ROLL_LOCK=16
uint32 CAP_FLAGS_HAS_PITCH_AXIS=32
uint32 CAP_FLAGS_HAS_PITCH_FOLLOW=64
uint32 CAP_FLAGS_HAS_PITCH_LOCK=128
uint32 CAP_FLAGS_HAS_YAW_AXIS=256
uint32 CAP_FLAGS_HAS_YAW_FOLLOW=512
uint32 CAP_FLAGS_HAS_YAW_LOCK=1024
uint32 CAP_FLAGS_SUPPORTS_INFINITE_YAW=2048

uint16 custom_cap_flags
float32 roll_min
float32 roll_max
float32 pitch_min
float32 pitch_max
float32 yaw_min
float32 yaw_max
