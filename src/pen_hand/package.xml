<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pen_hand</name>
  <version>0.1.0</version>
  <description>The pen-wiggling hand as a whole: in-process closed loop, orchestrator of the node graph, bag recorder and reader, and the pen-hand command (whose lab verbs pen_lab adds).</description>
  <maintainer email="maintainers@users.noreply.penhand.example">Penhand maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pen_common</exec_depend>
  <exec_depend>pen_controller_node</exec_depend>
  <exec_depend>pen_estimator_node</exec_depend>
  <exec_depend>pen_sim_node</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- launch, launch_ros: only launch/pen_hand.launch.py imports them (ros2 launch; not on PyPI) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <!-- python3-foxglove-sdk-pip: the Foxglove server of pen-hand run with its foxglove option (pen_hand/ros/foxglove_bridge.py); a rosdep pip key, pinned in requirements.txt -->
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- python3-rosbags-pip, python3-mcap-pip: rosdep's pip keys; the versions are pinned in the repository's requirements.txt -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
