# ESCTelemetry: ArduPilot ESC telemetry of every motor.
# Wire-compatible with MAVROS's mavros_msgs/msg/ESCTelemetry (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

mavros_msgs/ESCTelemetryItem[] esc_telemetry
