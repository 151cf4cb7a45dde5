<?xml version="1.0"?>
<package format="3">
  <name>mavros_msgs</name>
  <version>0.1.0</version>
  <description>deltanav's wire-compatible copy of MAVROS's mavros_msgs: every message and service of the
    ros2 branch, with the same package name, field names, types, order and constants, for machines without
    a MAVROS install. The build skips it when a real
    mavros_msgs is already on the underlay.</description>
  <maintainer email="dev@deltanav.org">deltanav developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>geographic_msgs</depend>
  <depend>rcl_interfaces</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <test_depend>ament_cmake_pytest</test_depend>
  <test_depend>python3-pytest</test_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
