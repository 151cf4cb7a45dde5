cmake_minimum_required(VERSION 3.8)
project(mavros_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/State.msg"
  "msg/ExtendedState.msg"
  "msg/PositionTarget.msg"
  "msg/AttitudeTarget.msg"
  "msg/ParamValue.msg"
  "srv/CommandBool.srv"
  "srv/SetMode.srv"
  "srv/CommandLong.srv"
  "srv/CommandTOL.srv"
  "srv/ParamGet.srv"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)

if(BUILD_TESTING)
  find_package(ament_cmake_pytest REQUIRED)
  ament_add_pytest_test(test_mavros_msgs test/test_mavros_msgs.py TIMEOUT 120)
endif()

ament_package()
