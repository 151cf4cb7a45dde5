# OnboardComputerStatus: an onboard computer's load, temperatures and links (ONBOARD_COMPUTER_STATUS).
# Wire-compatible with MAVROS's mavros_msgs/msg/OnboardComputerStatus (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

uint8 component

uint32 uptime
uint8 type
uint8[8] cpu_cores
uint8[10] cpu_combined
uint8[4] gpu_cores
uint8[10] gpu_combined
int8 temperature_board
int8[8] temperature_core
int16[4] fan_speed
uint32 ram_usage
uint32 ram_total
uint32[4] storage_type
uint32[4] storage_usage
uint32[4] storage_total
uint32[6] link_type
uint32[6] link_tx_rate
uint32[6] link_rx_rate
uint32[6] link_tx_max
uint32[6] link_rx_max
