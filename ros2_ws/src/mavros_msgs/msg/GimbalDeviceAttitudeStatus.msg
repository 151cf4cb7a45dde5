# GimbalDeviceAttitudeStatus: a gimbal device's attitude and flags (GIMBAL_DEVICE_ATTITUDE_STATUS).
# Wire-compatible with MAVROS's mavros_msgs/msg/GimbalDeviceAttitudeStatus (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint8 target_system
uint8 target_component

uint16 flags
uint16 FLAGS_RETRACT=1
uint16 FLAGS_NEUTRAL=2
uint16 FLAGS_ROLL_LOCK=4
uint16 FLAGS_PITCH_LOCK=8
uint16 FLAGS_YAW_LOCK=16

geometry_msgs/Quaternion q
float32 angular_velocity_x
float32 angular_velocity_y
float32 angular_velocity_z

uint32 failure_flags
uint32 ERROR_FLAGS_AT_ROLL_LIMIT=1
uint32 ERROR_FLAGS_AT_PITCH_LIMIT=2
uint32 ERROR_FLAGS_AT_YAW_LIMIT=4
uint32 ERROR_FLAGS_ENCODER_ERROR=8
uint32 ERROR_FLAGS_POWER_ERROR=16
uint32 ERROR_FLAGS_MOTOR_ERROR=32
uint32 ERROR_FLAGS_SOFTWARE_ERROR=64
uint32 ERROR_FLAGS_COMMS_ERROR=128
uint32 ERROR_FLAGS_CALIBRATION_RUNNING=256
