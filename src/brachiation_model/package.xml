<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>brachiation_model</name>
  <version>0.1.0</version>
  <description>ROS-free model of the 3-link underactuated brachiation robot: parameters, equations of motion, exact Jacobians.</description>
  <maintainer email="dev@example.com">brachiation developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- config/robots descriptions (brachiation_model.robots) -->
  <exec_depend>python3-yaml</exec_depend>
  <!-- optional: only brachiation_model.mjcf.MujocoPlant imports it -->
  <exec_depend>python3-mujoco-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
