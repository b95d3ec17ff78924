<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sango_policy</name>
  <version>0.1.0</version>
  <description>SANGO reward, Gymnasium env, PPO training/eval, the policy node and the sango CLI</description>
  <maintainer email="sango@example.org">SANGO team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sango_msgs_py</exec_depend>
  <exec_depend>sango_sim</exec_depend>
  <exec_depend>sango_grouping</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
