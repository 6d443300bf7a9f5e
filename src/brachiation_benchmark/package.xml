<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>brachiation_benchmark</name>
  <version>0.1.0</version>
  <description>Robustness benchmark: controllers and filters scored over thousands of perturbed in-process runs, spread over a Dask cluster, cached by content hash.</description>
  <maintainer email="dev@example.com">brachiation developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>brachiation_common</exec_depend>
  <exec_depend>brachiation_estimator</exec_depend>
  <exec_depend>brachiation_experiments</exec_depend>
  <exec_depend>brachiation_model</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
