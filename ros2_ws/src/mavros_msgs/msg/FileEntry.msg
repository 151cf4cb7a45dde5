# FileEntry: one entry of an FCU file-system listing (MAVLink FTP).
# Wire-compatible with MAVROS's mavros_msgs/msg/FileEntry (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint8 TYPE_FILE=0
uint8 TYPE_DIRECTORY=1

string name
uint8 type
uint64 size
