<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>chaser_sim</name>
  <version>0.1.0</version>
  <description>Chaser simulator node: exact zero-order-hold propagation of the shared dynamics (double integrator or Clohessy-Wiltshire), or the flight-grade Basilisk plant (target and chaser as spacecraft around the Earth with J2 and drag, the chaser's state in the target's LVLH frame), under per-axis thruster saturation, in lockstep with the controller or on a wall timer; publishes odometry and /clock.</description>
  <maintainer email="maintainers@debris-gnc.org">Debris GNC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>debris_core</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- bsk (pip, Basilisk; model basilisk only): no rosdep key, see README.md -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
