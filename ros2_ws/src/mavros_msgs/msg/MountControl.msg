# MountControl: a mount / gimbal pointing command (MAV_CMD_DO_MOUNT_CONTROL).
# Wire-compatible with MAVROS's mavros_msgs/msg/MountControl (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint8 mode
uint8 MAV_MOUNT_MODE_RETRACT=0
uint8 MAV_MOUNT_MODE_NEUTRAL=1
uint8 MAV_MOUNT_MODE_MAVLINK_TARGETING=2
uint8 MAV_MOUNT_MODE_RC_TARGETING=3
uint8 MAV_MOUNT_MODE_GPS_POINT=4

float32 pitch
float32 roll
float32 yaw
float32 altitude
float32 latitude
float32 longitude
