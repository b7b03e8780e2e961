<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>corhda_bringup</name>
  <version>0.1.0</version>
  <description>CORHDA bringup: launch files (demo, sim, hardware), per-node params files, scenarios.</description>
  <maintainer email="corhda@example.com">CORHDA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>corhda_ros</exec_depend>
  <exec_depend>corhda_hw_sim</exec_depend>
  <exec_depend>corhda_control</exec_depend>
  <exec_depend>corhda_fd</exec_depend>
  <exec_depend>corhda_trajectory</exec_depend>
  <exec_depend>corhda_launch</exec_depend>
  <exec_depend>corhda_viz</exec_depend>
  <exec_depend>corhda_vision</exec_depend>

  <test_depend>corhda_bridge</test_depend>
  <test_depend>rclpy</test_depend>
  <test_depend>python3-yaml</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
