# CellularStatus: the state of a cellular modem link (CELLULAR_STATUS).
# Wire-compatible with MAVROS's mavros_msgs/msg/CellularStatus (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint8 status
uint8 failure_reason
uint8 type
uint8 quality
uint16 mcc
uint16 mnc
uint16 lac
