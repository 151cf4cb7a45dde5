cmake_minimum_required(VERSION 3.16)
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

# 125 interfaces make some 900 type-support sources, each a compile of the same heavy headers. Compiled in
# batches of 16 per file (a unity build) these targets build about 5 times faster. The others stay one compile
# per file: the generator_c and generator_py sources repeat static names from file to file, and
# introspection_cpp specialises a template that an earlier source of a batch has already instantiated.
foreach(_ts rosidl_typesupport_c rosidl_typesupport_cpp rosidl_typesupport_introspection_c
            rosidl_typesupport_fastrtps_c rosidl_typesupport_fastrtps_cpp)
  if(TARGET ${PROJECT_NAME}__${_ts})
    set_target_properties(${PROJECT_NAME}__${_ts} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 16)
    # each source declares the functions of the types it uses; batched, the declarations repeat
    target_compile_options(${PROJECT_NAME}__${_ts} PRIVATE -Wno-redundant-decls)
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)

if(BUILD_TESTING)
  find_package(ament_cmake_pytest REQUIRED)
  ament_add_pytest_test(test_mavros_msgs test/test_mavros_msgs.py TIMEOUT 120)
endif()

ament_package()
