<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>corhda_launch</name>
  <version>0.1.0</version>
  <description>CORHDA launcher: scenarios and the graph table, the launcher (separate processes or composed), lifecycle driving, the children's ROS environment, the `corhda launch` verb.</description>
  <maintainer email="corhda@example.com">CORHDA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>corhda_kinematics</exec_depend>
  <exec_depend>corhda_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
