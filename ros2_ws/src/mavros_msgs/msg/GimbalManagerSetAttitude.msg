# GimbalManagerSetAttitude: an attitude command to a gimbal manager (GIMBAL_MANAGER_SET_ATTITUDE).
# Wire-compatible with MAVROS's mavros_msgs/msg/GimbalManagerSetAttitude (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint8 target_system
uint8 target_component

uint32 flags
uint32 GIMBAL_MANAGER_FLAGS_RETRACT=1
uint32 GIMBAL_MANAGER_FLAGS_NEUTRAL=2
uint32 GIMBAL_MANAGER_FLAGS_ROLL_LOCK=4
uint32 GIMBAL_MANAGER_FLAGS_PITCH_LOCK=8
uint32 GIMBAL_MANAGER_FLAGS_YAW_LOCK=16

uint8 gimbal_device_id

geometry_msgs/Quaternion q
float32 angular_velocity_x
float32 angular_velocity_y
float32 angular_velocity_z
