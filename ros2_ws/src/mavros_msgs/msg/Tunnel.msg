# Tunnel: an opaque payload carried over MAVLink (TUNNEL).
# Wire-compatible with MAVROS's mavros_msgs/msg/Tunnel (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint8 target_system
uint8 target_component
uint16 payload_type
uint8 payload_length
uint8[128] payload

uint16 PAYLOAD_TYPE_UNKNOWN=0
uint16 PAYLOAD_TYPE_STORM32_RESERVED0=200
uint16 PAYLOAD_TYPE_STORM32_RESERVED1=201
uint16 PAYLOAD_TYPE_STORM32_RESERVED2=202
uint16 PAYLOAD_TYPE_STORM32_RESERVED3=203
uint16 PAYLOAD_TYPE_STORM32_RESERVED4=204
uint16 PAYLOAD_TYPE_STORM32_RESERVED5=205
uint16 PAYLOAD_TYPE_STORM32_RESERVED6=206
uint16 PAYLOAD_TYPE_STORM32_RESERVED7=207
uint16 PAYLOAD_TYPE_STORM32_RESERVED8=208
uint16 PAYLOAD_TYPE_STORM32_RESERVED9=209
