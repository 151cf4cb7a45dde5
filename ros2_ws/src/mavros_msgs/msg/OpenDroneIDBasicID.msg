# OpenDroneIDBasicID: Remote ID: the basic identity of the aircraft (OPEN_DRONE_ID_BASIC_ID).
# Wire-compatible with MAVROS's mavros_msgs/msg/OpenDroneIDBasicID (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

uint8 ID_TYPE_NONE=0
uint8 ID_TYPE_SERIAL_NUMBER=1
uint8 ID_TYPE_CAA_REGISTRATION_ID=2
uint8 ID_TYPE_UTM_ASSIGNED_UUID=3
uint8 ID_TYPE_SPECIFIC_SESSION_ID=4
uint8 UA_TYPE_NONE=0
uint8 UA_TYPE_AEROPLANE=1
uint8 UA_TYPE_HELICOPTER_OR_MULTIROTOR=2
uint8 UA_TYPE_GYROPLANE=3
uint8 UA_TYPE_HYBRID_LIFT=4
uint8 UA_TYPE_ORNITHOPTER=5
uint8 UA_TYPE_GLIDER=6
uint8 UA_TYPE_KITE=7
uint8 UA_TYPE_FREE_BALLOON=8
uint8 UA_TYPE_CAPTIVE_BALLOON=9
uint8 UA_TYPE_AIRSHIP=10
uint8 UA_TYPE_FREE_FALL_PARACHUTE=11
uint8 UA_TYPE_ROCKET=12
uint8 UA_TYPE_TETHERED_POWERED_AIRCRAFT=13
uint8 UA_TYPE_GROUND_OBSTACLE=14
uint8 UA_TYPE_OTHER=15

std_msgs/Header header
string id_or_mac
uint8 id_type
uint8 ua_type
string uas_id
