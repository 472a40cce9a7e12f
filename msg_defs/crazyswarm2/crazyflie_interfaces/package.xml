<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>crazyflie_interfaces</name>
  <version>0.1.0</version>
  <description>Crazyswarm2's crazyflie_interfaces, the subset lingp_mpc_ros uses (same names and fields, so the same type hashes): setpoints FullState, Position, VelocityWorld, Hover; services Takeoff, Land, GoTo, NotifySetpointsStop. Built only where the real package is not importable.</description>
  <maintainer email="lingp-mpc-ros@example.org">lingp_mpc_ros developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
