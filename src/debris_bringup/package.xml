<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>debris_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up: the mission launcher (starts the recorder and the graph's executables with one parameter file, supervises them, then computes the metrics and plots from the bag) and the installed parameter and world files (config/*.yaml).</description>
  <maintainer email="maintainers@debris-gnc.org">Debris GNC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>debris_core</exec_depend>
  <exec_depend>debris_analysis</exec_depend>
  <!-- the executables the launcher starts -->
  <exec_depend>debris_bag</exec_depend>
  <exec_depend>chaser_sim</exec_depend>
  <exec_depend>debris_queue</exec_depend>
  <exec_depend>apf_planner</exec_depend>
  <exec_depend>nmpc_controller</exec_depend>
  <!-- started only on request: the launcher's view option, launch argument view:=true -->
  <exec_depend>debris_viz</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- launch/mission.launch.py (ros2 launch on a stock Jazzy install; not on PyPI) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
