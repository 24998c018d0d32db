<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>debris_viz</name>
  <version>0.1.0</version>
  <description>Live view of the running mission graph in Foxglove: a node that subscribes to the topic contract and serves, through the Foxglove SDK's WebSocket server, a 3D scene (keep-out spheres, targets numbered in visiting order, the current leg, the flown trail, the chaser's marker, velocity and frame) and the mission and NMPC status values. The Foxglove SDK (PyPI foxglove-sdk) has no rosdep key: see README.md.</description>
  <maintainer email="maintainers@debris-gnc.org">Debris GNC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>debris_core</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
