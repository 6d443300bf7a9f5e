<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>brachiation_control</name>
  <version>0.1.0</version>
  <description>Nonlinear optimal H-infinity controller (Riccati re-solved every tick) and controller node.</description>
  <maintainer email="dev@example.com">brachiation developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>brachiation_common</exec_depend>
  <exec_depend>brachiation_model</exec_depend>
  <exec_depend>brachiation_msgs</exec_depend>
  <exec_depend>python3-casadi-pip</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
