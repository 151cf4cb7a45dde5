# GPSRTK: RTK baseline data of a GPS receiver (GPS_RTK / GPS2_RTK).
# Wire-compatible with MAVROS's mavros_msgs/msg/GPSRTK (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint8 rtk_receiver_id
int16 wn
uint32 tow
uint8 rtk_health
uint8 rtk_rate
uint8 nsats
int32 baseline_a
int32 baseline_b
int32 baseline_c
uint32 accuracy
int32 iar_num_hypotheses
