<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>icub_real_adapter</name>
  <version>0.1.0</version>
  <description>The graph's robot topics on a real iCub through yarp-devices-ros2 (in place of icub_bridge)</description>
  <maintainer email="maintainers@users.noreply.example">iCub grounding maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>icub_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <!-- built by scripts/build_msgs.sh from ros_ws/interfaces/yarp_control_msgs -->
  <exec_depend>yarp_control_msgs</exec_depend>
  <!-- pip-installed by scripts/setup.sh: icub_sim -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
