<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>perception_geometry</name>
  <version>0.1.0</version>
  <description>Camera and table geometry both perception nodes share: the eye pose from the joints, pixels on the table plane, joints by time stamp</description>
  <maintainer email="maintainers@users.noreply.example">iCub grounding maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- pip-installed by scripts/setup.sh: icub_sim, pybullet -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
