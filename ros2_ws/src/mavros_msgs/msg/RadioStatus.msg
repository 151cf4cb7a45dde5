# RadioStatus: the state of a telemetry radio (RADIO_STATUS).
# Wire-compatible with MAVROS's mavros_msgs/msg/RadioStatus (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint8 rssi
uint8 remrssi
uint8 txbuf
uint8 noise
uint8 remnoise
uint16 rxerrors
uint16 fixed

float32 rssi_dbm
float32 remrssi_dbm
