<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>debris_bag</name>
  <version>0.1.0</version>
  <description>rosbag2-compatible MCAP recording and playback without rosbag2: the bag writer and metadata reader, the recorder node (rosbag2 QoS adaptation, message definitions from the ament index), the replay command and the repair of truncated bags.</description>
  <maintainer email="maintainers@debris-gnc.org">Debris GNC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- message types of the recorder's default topics (the topic contract), imported by name -->
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>debris_core</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- mcap, zstandard (pip): no rosdep key, see README.md -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>mcap-ros2-support</test_depend>
  <test_depend>std_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
