<?xml version="1.0"?>
<package format="3">
  <name>uav_interfaces</name>
  <version>0.1.0</version>
  <description>deltanav interfaces: Delta-LiDAR scans, episode events, agent steps, policy weights and the lockstep services.</description>
  <maintainer email="dev@deltanav.org">deltanav developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <test_depend>ament_cmake_pytest</test_depend>
  <test_depend>python3-pytest</test_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
