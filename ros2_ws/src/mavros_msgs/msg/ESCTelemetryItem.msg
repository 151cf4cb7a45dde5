# ESCTelemetryItem: ArduPilot ESC telemetry of one motor.
# Wire-compatible with MAVROS's mavros_msgs/msg/ESCTelemetryItem (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

float32 temperature
float32 voltage
float32 current
float32 totalcurrent
int32 rpm
uint16 count
