<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>debris_testing</name>
  <version>0.1.0</version>
  <description>Test support: the stand-in flight computer node (own plant, noisy navigation output, thruster commands), the recorder started as a process, an rclpy context and a polling helper for fixtures, a bag reader for the recorded transforms, a Foxglove WebSocket client, and shared test worlds.</description>
  <maintainer email="maintainers@debris-gnc.org">Debris GNC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>debris_analysis</exec_depend>
  <exec_depend>debris_bringup</exec_depend>
  <exec_depend>debris_eval</exec_depend>
  <exec_depend>debris_core</exec_depend>
  <exec_depend>debris_bag</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>
  <exec_depend>python3-protobuf</exec_depend>
  <exec_depend>python3-websockets</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>ament_flake8</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
