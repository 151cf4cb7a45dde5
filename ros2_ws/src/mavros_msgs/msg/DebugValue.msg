# DebugValue: one debug value, vector or array from the FCU (DEBUG, DEBUG_VECT, DEBUG_FLOAT_ARRAY, NAMED_VALUE_*).
# Wire-compatible with MAVROS's mavros_msgs/msg/DebugValue (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

int32 index
int32 array_id

string name

float32 value_float
int32 value_int
float32[] data

uint8 type
uint8 TYPE_DEBUG=0
uint8 TYPE_DEBUG_VECT=1
uint8 TYPE_DEBUG_FLOAT_ARRAY=2
uint8 TYPE_NAMED_VALUE_FLOAT=3
uint8 TYPE_NAMED_VALUE_INT=4
