# RTKBaseline: an RTK baseline reported by the FCU (GPS_RTK).
# Wire-compatible with MAVROS's mavros_msgs/msg/RTKBaseline (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint32 time_last_baseline_ms
uint8 rtk_receiver_id
uint16 wn
uint32 tow
uint8 rtk_health
uint8 rtk_rate
uint8 nsats

uint8 baseline_coords_type
uint8 RTK_BASELINE_COORDINATE_SYSTEM_ECEF=0
uint8 RTK_BASELINE_COORDINATE_SYSTEM_NED=1

int32 baseline_a_mm
int32 baseline_b_mm
int32 baseline_c_mm
uint32 accuracy
int32 iar_num_hypotheses
