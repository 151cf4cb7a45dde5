<?xml version="1.0"?>
<package format="3">
  <name>ppo_gru_agent</name>
  <version>0.1.0</version>
  <description>Recurrent PPO (GRU/LSTM) actor-critic, train/evaluate/compare/export CLIs, policy_node, trainer_node and the shipped checkpoints.</description>
  <maintainer email="dev@deltanav.org">deltanav developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>uav_common</exec_depend>
  <exec_depend>uav_sim</exec_depend>
  <exec_depend>lidar_delta</exec_depend>
  <exec_depend>uav_interfaces</exec_depend>
  <exec_depend>mavros_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- pip only (tools/requirements.txt, docs/setup.md): torch, gymnasium, numba, safetensors, onnx, onnxruntime, tqdm -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
