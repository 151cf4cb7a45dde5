# OpenDroneIDSystem: Remote ID: operator position and area of operation (OPEN_DRONE_ID_SYSTEM).
# Wire-compatible with MAVROS's mavros_msgs/msg/OpenDroneIDSystem (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint8 LOCATION_TYPE_TAKEOFF=0
uint8 LOCATION_TYPE_LIVE_GNSS=1
uint8 LOCATION_TYPE_FIXED=2
uint8 CLASSIFICATION_TYPE_UNDECLARED=0
uint8 CLASSIFICATION_TYPE_EU=1

std_msgs/Header header
string id_or_mac
uint8 operator_location_type
uint8 classification_type
int32 operator_latitude
int32 operator_longitude
uint16 area_count
uint16 area_radius
float32 area_ceiling
float32 area_floor
uint8 category_eu
uint8 class_eu
float32 operator_altitude_geo
