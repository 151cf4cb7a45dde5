cmake_minimum_required(VERSION 3.8)
project(mavros_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(geographic_msgs REQUIRED)
find_package(rcl_interfaces REQUIRED)

# every MAVROS interface (ros2 branch); test/mavros_upstream.json holds their upstream field lists
file(GLOB _msgs RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/msg/*.msg")
file(GLOB _srvs RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/srv/*.srv")
list(SORT _msgs)
list(SORT _srvs)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${_msgs}
  ${_srvs}
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs geographic_msgs rcl_interfaces
)

ament_export_dependencies(rosidl_default_runtime)

if(BUILD_TESTING)
  find_package(ament_cmake_pytest REQUIRED)
  ament_add_pytest_test(test_mavros_msgs test/test_mavros_msgs.py TIMEOUT 120)
endif()

ament_package()
