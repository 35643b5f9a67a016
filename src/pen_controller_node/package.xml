<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pen_controller_node</name>
  <version>0.1.0</version>
  <description>Impedance controller of the pen-wiggling hand (study section 5, eqs 5.1-5.10) and its pen_controller node.</description>
  <maintainer email="maintainers@users.noreply.penhand.example">Penhand maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>pen_common</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
