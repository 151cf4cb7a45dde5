cmake_minimum_required(VERSION 3.8)
project(uav_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ScanDelta.msg"
  "msg/EpisodeEvent.msg"
  "msg/AgentStep.msg"
  "msg/PolicyWeights.msg"
  "srv/StepSim.srv"
  "srv/ResetEpisode.srv"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)

if(BUILD_TESTING)
  find_package(ament_cmake_pytest REQUIRED)
  ament_add_pytest_test(test_uav_interfaces test/test_uav_interfaces.py TIMEOUT 120)
endif()

ament_package()
