<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>brachiation_experiments</name>
  <version>0.1.0</version>
  <description>Closed-loop experiments: scenario files, rosbag recorder, bag analysis, reproduction of the paper tables.</description>
  <maintainer email="dev@example.com">brachiation developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>brachiation_common</exec_depend>
  <exec_depend>brachiation_control</exec_depend>
  <exec_depend>brachiation_estimator</exec_depend>
  <exec_depend>brachiation_model</exec_depend>
  <exec_depend>brachiation_msgs</exec_depend>
  <exec_depend>brachiation_planner</exec_depend>
  <exec_depend>brachiation_sim</exec_depend>
  <exec_depend>python3-imageio-ffmpeg-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
