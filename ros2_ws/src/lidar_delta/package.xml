<?xml version="1.0"?>
<package format="3">
  <name>lidar_delta</name>
  <version>0.1.0</version>
  <description>SE(2) scan registration and Delta-LiDAR differencing (pure Python) and delta_node.</description>
  <maintainer email="dev@deltanav.org">deltanav developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>uav_common</exec_depend>
  <exec_depend>uav_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- pip only (tools/requirements.txt, docs/setup.md): numba -->

  <test_depend>python3-pytest</test_depend>
  <!-- tests, pip only: hypothesis; the parity tests also use uav_sim and pybullet when they are there (uav_sim depends on lidar_delta) -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
