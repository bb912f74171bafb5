<?xml version="1.0"?>
<package format="3">
  <name>yarp_control_msgs</name>
  <version>0.1.0</version>
  <description>The command messages and services of yarp-devices-ros2's controlBoard_nws_ros2, written
    from its published field table so that the DDS type names match the robot's driver. Built by
    scripts/build_msgs.sh into .venv; icub_real_adapter and the tests' stand-in driver use it.</description>
  <maintainer email="maintainers@example.org">icub-grounding maintainers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_generator_c</buildtool_depend>
  <buildtool_depend>rosidl_typesupport_fastrtps_c</buildtool_depend>
  <buildtool_depend>rosidl_typesupport_introspection_c</buildtool_depend>
  <buildtool_depend>rosidl_typesupport_c</buildtool_depend>
  <buildtool_depend>rosidl_generator_py</buildtool_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
