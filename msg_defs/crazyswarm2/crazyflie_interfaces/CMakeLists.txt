# A stand-in for the real package, same names and fields (msg_defs/crazyswarm2/README.md); tools/setup_env.sh
# builds it only where the real one is not importable, and injects the wheels' include fix
# (msg_defs/cmake/drop_manylinux_includes.cmake) from outside, so this file stays the plain upstream form.
cmake_minimum_required(VERSION 3.24)
project(crazyflie_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

file(GLOB _msgs RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS msg/*.msg)
file(GLOB _srvs RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS srv/*.srv)

rosidl_generate_interfaces(${PROJECT_NAME} ${_msgs} ${_srvs} DEPENDENCIES builtin_interfaces std_msgs geometry_msgs)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
