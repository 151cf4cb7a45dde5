# HilSensor: simulated IMU, magnetometer and baro readings for hardware-in-the-loop (HIL_SENSOR).
# Wire-compatible with MAVROS's mavros_msgs/msg/HilSensor (ros2 branch): the same fields, types,
# order, constants and defaults, so code and nodes built against either work with the other.

std_msgs/Header header

geometry_msgs/Vector3 acc
geometry_msgs/Vector3 gyro
geometry_msgs/Vector3 mag
float32 abs_pressure
float32 diff_pressure
float32 pressure_alt
float32 temperature
uint32 fields_updated
