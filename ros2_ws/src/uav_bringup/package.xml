<?xml version="1.0"?>
<package format="3">
  <name>uav_bringup</name>
  <version>0.1.0</version>
  <description>Profiles, launch files, record/replay of scan topics (rosbag2) and the supervisor behind "deltanav up".</description>
  <maintainer email="dev@deltanav.org">deltanav developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>uav_common</exec_depend>
  <exec_depend>uav_sim</exec_depend>
  <exec_depend>lidar_delta</exec_depend>
  <exec_depend>offboard_bridge</exec_depend>
  <exec_depend>ppo_gru_agent</exec_depend>
  <exec_depend>uav_interfaces</exec_depend>
  <exec_depend>mavros_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- pip only (tools/requirements.txt, docs/setup.md): mcap, rosbags, torch -->

  <test_depend>python3-pytest</test_depend>
  <!-- tests, pip only: mcap-ros2-support -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
