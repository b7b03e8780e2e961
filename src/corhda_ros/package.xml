<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>corhda_ros</name>
  <version>0.1.0</version>
  <description>CORHDA ROS plumbing shared by every node and tool: the topic contract, corhda_msgs &lt;-&gt; numpy conversions, QoS profiles, executor and run_node.</description>
  <maintainer email="corhda@example.com">CORHDA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>corhda_drive</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>corhda_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
