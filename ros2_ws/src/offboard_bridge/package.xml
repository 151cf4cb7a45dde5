<?xml version="1.0"?>
<package format="3">
  <name>offboard_bridge</name>
  <version>0.1.0</version>
  <description>MAVROS emulation over MAVLink (pymavlink): bridge_node.</description>
  <maintainer email="dev@deltanav.org">deltanav developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>uav_common</exec_depend>
  <exec_depend>mavros_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- pip only (tools/requirements.txt, docs/setup.md): pymavlink -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>uav_sim</test_depend>
  <!-- tests, pip only: hypothesis -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
