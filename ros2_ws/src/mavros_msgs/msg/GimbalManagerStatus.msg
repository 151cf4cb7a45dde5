# GimbalManagerStatus: a gimbal manager's state and who controls it (GIMBAL_MANAGER_STATUS).
# Wire-compatible with MAVROS's mavros_msgs/msg/GimbalManagerStatus (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint32 flags
uint32 GIMBAL_MANAGER_FLAGS_RETRACT=1
uint32 GIMBAL_MANAGER_FLAGS_NEUTRAL=2
uint32 GIMBAL_MANAGER_FLAGS_ROLL_LOCK=4
uint32 GIMBAL_MANAGER_FLAGS_PITCH_LOCK=8
uint32 GIMBAL_MANAGER_FLAGS_YAW_LOCK=16

uint8 gimbal_device_id

uint8 sysid_primary
uint8 compid_primary
uint8 sysid_secondary
uint8 compid_secondary
