<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grounding_lab</name>
  <version>0.1.0</version>
  <description>The offline lab: the paper's Jordan P-RNN, its data, training, evaluation and reports</description>
  <maintainer email="maintainers@users.noreply.example">iCub grounding maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pip-installed by scripts/setup.sh: dtaidistance, icub_sim, ray -->
  <!-- the fused trainer (fused.cpp) is built by g++ (Debian build-essential) at setup -->
  <exec_depend>build-essential</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
