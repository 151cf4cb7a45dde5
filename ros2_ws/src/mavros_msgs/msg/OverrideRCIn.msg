# OverrideRCIn: RC channel overrides sent to the FCU (RC_CHANNELS_OVERRIDE).
# Wire-compatible with MAVROS's mavros_msgs/msg/OverrideRCIn (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint16 CHAN_RELEASE=0
uint16 CHAN_NOCHANGE=65535

uint16[18] channels
