# LandingTarget: the position of a landing target (LANDING_TARGET).
# Wire-compatible with MAVROS's mavros_msgs/msg/LandingTarget (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint8 GLOBAL=0
uint8 LOCAL_NED=2
uint8 MISSION=3
uint8 GLOBAL_RELATIVE_ALT=4
uint8 LOCAL_ENU=5
uint8 GLOBAL_INT=6
uint8 GLOBAL_RELATIVE_ALT_INT=7
uint8 LOCAL_OFFSET_NED=8
uint8 BODY_NED=9
uint8 BODY_OFFSET_NED=10
uint8 GLOBAL_TERRAIN_ALT=11
uint8 GLOBAL_TERRAIN_ALT_INT=12

uint8 LIGHT_BEACON=0
uint8 RADIO_BEACON=1
uint8 VISION_FIDUCIAL=2
uint8 VISION_OTHER=3

uint8 target_num
uint8 frame
float32[2] angle
float32 distance
float32[2] size
geometry_msgs/Pose pose
uint8 type
