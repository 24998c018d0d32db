<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>debris_eval</name>
  <version>0.1.0</version>
  <description>Evaluation without ROS: mission parameter files read into the nodes' dataclasses, the headless mission loop that composes the nodes' cores, the baselines of the paper's Table I (the paper's APF, grid A*), delta-v lower bounds, the minimum-fuel mission optimum and Monte Carlo campaigns.</description>
  <maintainer email="maintainers@debris-gnc.org">Debris GNC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>debris_core</exec_depend>
  <exec_depend>debris_queue</exec_depend>
  <exec_depend>apf_planner</exec_depend>
  <exec_depend>nmpc_controller</exec_depend>
  <exec_depend>chaser_sim</exec_depend>
  <exec_depend>debris_analysis</exec_depend>
  <exec_depend>debris_bringup</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-networkx</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- dask[distributed] (pip, test_baselines): no rosdep key, see README.md -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
