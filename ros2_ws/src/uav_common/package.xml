<?xml version="1.0"?>
<package format="3">
  <name>uav_common</name>
  <version>0.1.0</version>
  <description>What every deltanav node shares: declared parameters with their ranges, and the node main().</description>
  <maintainer email="dev@deltanav.org">deltanav developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
