# GimbalDeviceSetAttitude: an attitude command to a gimbal device (GIMBAL_DEVICE_SET_ATTITUDE).
# Wire-compatible with MAVROS's mavros_msgs/msg/GimbalDeviceSetAttitude (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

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
