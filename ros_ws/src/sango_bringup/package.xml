<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sango_bringup</name>
  <version>0.2.0</version>
  <description>Launch files, parameter YAML, RViz config and the graph description of SANGO (no library code)</description>
  <maintainer email="sango@example.org">SANGO team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>sango_sim</exec_depend>
  <exec_depend>sango_grouping</exec_depend>
  <exec_depend>sango_policy</exec_depend>
  <exec_depend>rviz2</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
