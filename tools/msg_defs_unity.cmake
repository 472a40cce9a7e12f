# Injected into the msg_defs/ build by tools/setup_env.sh (CMAKE_PROJECT_INCLUDE, after project()).
# Unity build: each generated target compiles its ~15 sources as 2 translation units, so the
# heavy Fast CDR / rosidl C++ headers are parsed twice per target, not 15 times; the build
# needs about half the CPU time (measured in the README), and the libraries export the same
# symbols. Two targets' generated sources cannot share a translation unit and stay one file per
# unit: rosidl_generator_c's *__description.c files each define the same static names, and
# rosidl_typesupport_introspection_cpp specialises a function template after another file of
# the same unit has instantiated it. A new message that breaks the build the same way goes here.
set(CMAKE_UNITY_BUILD ON)
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL set_target_properties
  ${PROJECT_NAME}__rosidl_generator_c
  ${PROJECT_NAME}__rosidl_typesupport_introspection_cpp
  PROPERTIES UNITY_BUILD OFF)
