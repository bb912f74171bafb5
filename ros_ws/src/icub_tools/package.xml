<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>icub_tools</name>
  <version>0.1.0</version>
  <description>The demo, the soak and the benchmarks, on top of the graph harness</description>
  <maintainer email="maintainers@users.noreply.example">iCub grounding maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>grounding_lab</exec_depend>
  <exec_depend>grounding_net</exec_depend>
  <exec_depend>head_tracker</exec_depend>
  <exec_depend>icub_graph</exec_depend>
  <exec_depend>icub_ros</exec_depend>
  <exec_depend>icub_viewer</exec_depend>
  <exec_depend>object_detector</exec_depend>
  <exec_depend>perception_geometry</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>word_teacher</exec_depend>
  <!-- pip-installed by scripts/setup.sh: icub_sim, pybullet -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
