<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>corhda_ros2cli</name>
  <version>0.1.0</version>
  <description>CORHDA ros2 fallback: the ros2cli verbs (run, bag, topic, node, param, interface, launch refusal, pkg prefix) for ROS 2 installs without ros2cli (the PyPI wheels).</description>
  <maintainer email="corhda@example.com">CORHDA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>corhda_ros</exec_depend>
  <exec_depend>corhda_bag</exec_depend>
  <exec_depend>corhda_launch</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosidl_adapter</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>corhda_msgs</test_depend>
  <test_depend>corhda_testing</test_depend>
  <test_depend>corhda_viz</test_depend>
  <test_depend>corhda_vision</test_depend>
  <test_depend>corhda_trajectory</test_depend>
  <test_depend>corhda_fd</test_depend>
  <test_depend>std_msgs</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
