# CompanionProcessStatus: the health of a companion-computer process, reported to the FCU as a HEARTBEAT.
# Wire-compatible with MAVROS's mavros_msgs/msg/CompanionProcessStatus (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint8 state
uint8 component

uint8 MAV_STATE_UNINIT=0
uint8 MAV_STATE_BOOT=1
uint8 MAV_STATE_CALIBRATING=2
uint8 MAV_STATE_STANDBY=3
uint8 MAV_STATE_ACTIVE=4
uint8 MAV_STATE_CRITICAL=5
uint8 MAV_STATE_EMERGENCY=6
uint8 MAV_STATE_POWEROFF=7
uint8 MAV_STATE_FLIGHT_TERMINATION=8

uint8 MAV_COMP_ID_OBSTACLE_AVOIDANCE=196
uint8 MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY=197
