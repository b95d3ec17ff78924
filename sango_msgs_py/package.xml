<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sango_msgs_py</name>
  <version>0.2.0</version>
  <description>SANGO's ROS interface library: topic names, QoS, frames, message &lt;-&gt; core conversions, ROS parameters from config dataclasses, the nodes' shared main()</description>
  <maintainer email="sango@example.org">SANGO team</maintainer>
  <license>Apache-2.0</license>
  <!-- The pure-Python core libraries it imports (sango-sim-core, sango-grouping-core) are pip packages, declared in
       setup.cfg's install_requires; this file lists the ROS packages it imports. -->

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
