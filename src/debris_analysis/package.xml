<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>debris_analysis</name>
  <version>0.1.0</version>
  <description>Mission analysis without rclpy: decodes a recording (bag folder or .mcap) into arrays, computes the mission metrics and the paper's eight, prints tables and draws plots (analyze), and compares a controller's answers to a replayed flight with the recorded ones (regress).</description>
  <maintainer email="maintainers@debris-gnc.org">Debris GNC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>debris_core</exec_depend>
  <exec_depend>debris_bag</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- mcap (pip): no rosdep key, see README.md -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
