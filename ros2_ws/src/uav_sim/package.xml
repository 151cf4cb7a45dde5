<?xml version="1.0"?>
<package format="3">
  <name>uav_sim</name>
  <version>0.1.0</version>
  <description>pybullet corridor/tunnel world, PX4-like vehicle and flight controller, LiDAR, reward, gymnasium env, PX4-SITL-like MAVLink endpoint and sim_node.</description>
  <maintainer email="dev@deltanav.org">deltanav developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>uav_common</exec_depend>
  <exec_depend>lidar_delta</exec_depend>
  <exec_depend>uav_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- pip only (tools/requirements.txt, docs/setup.md): pybullet, gymnasium, numba, pymavlink -->

  <test_depend>python3-pytest</test_depend>
  <!-- tests, pip only: hypothesis, mavsdk -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
