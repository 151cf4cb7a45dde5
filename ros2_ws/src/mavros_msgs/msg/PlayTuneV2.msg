# PlayTuneV2: a tune for the FCU to play (PLAY_TUNE_V2).
# Wire-compatible with MAVROS's mavros_msgs/msg/PlayTuneV2 (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint8 QBASIC1_1=1
uint8 MML_MODERN=2

uint8 format
string tune
