<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pen_lab</name>
  <version>0.1.0</version>
  <description>The lab of the pen-wiggling hand, beside the product (pen_hand): experiments of the study (sweeps, phase portraits, period detection, the section 4.3 drop), the calibration (Pareto front), the report and its figures, the linear model of the loop, the executor (local processes or Dask), and their pen-hand verbs.</description>
  <maintainer email="maintainers@users.noreply.penhand.example">Penhand maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pen_common</exec_depend>
  <exec_depend>pen_controller_node</exec_depend>
  <exec_depend>pen_estimator_node</exec_depend>
  <exec_depend>pen_hand</exec_depend>
  <exec_depend>pen_sim_node</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-dask-pip</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- python3-dask-pip, python3-distributed-pip: rosdep's pip keys; the versions are pinned in the repository's requirements.txt -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
