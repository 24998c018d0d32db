<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>debris_queue</name>
  <version>0.1.0</version>
  <description>Target queue node: loads the debris world file, orders the targets (the paper's polygon, Algorithm 1, or a fast-tsp shortest tour on straight-line or planned-leg costs) and publishes the latched tour and obstacle spheres.</description>
  <maintainer email="maintainers@debris-gnc.org">Debris GNC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>debris_core</exec_depend>
  <exec_depend>apf_planner</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- fast-tsp (pip): no rosdep key, see README.md -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
