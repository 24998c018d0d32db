<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nmpc_controller</name>
  <version>0.1.0</version>
  <description>NMPC node: tracks the planned leg with a CasADi NMPC under thruster saturation and soft keep-out constraints, on Kalman-filtered odometry and a minimum-fuel (Clarabel SOCP) or path-following reference; one acceleration command per control period. Holds a small C extension (the per-period arithmetic of the DAQP real-time iteration).</description>
  <maintainer email="maintainers@debris-gnc.org">Debris GNC maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- _rti_kernel.c: Python's C API (a C compiler comes with the build tools) -->
  <build_depend>python3-dev</build_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>debris_core</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>casadi-pip</exec_depend>
  <!-- clarabel and daqp (pip): no rosdep key, see README.md -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
