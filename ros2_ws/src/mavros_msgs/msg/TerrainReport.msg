# TerrainReport: terrain data at a point (TERRAIN_REPORT).
# Wire-compatible with MAVROS's mavros_msgs/msg/TerrainReport (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

float64 latitude
float64 longitude
uint16 spacing
float32 terrain_height
float32 current_height
uint16 pending
uint16 loaded
