<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>corhda_tools</name>
  <version>0.1.0</version>
  <description>CORHDA tools: the corhda CLI (it assembles every package's sub-commands), the demo, the Foxglove snapshot of a running demo, slow_day (a slow machine on demand); the offline evaluation is corhda_eval's.</description>
  <maintainer email="corhda@example.com">CORHDA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>corhda_msgs</exec_depend>
  <exec_depend>corhda_kinematics</exec_depend>
  <exec_depend>corhda_ros</exec_depend>
  <exec_depend>corhda_bag</exec_depend>
  <exec_depend>corhda_launch</exec_depend>
  <exec_depend>corhda_viz</exec_depend>
  <exec_depend>corhda_vision</exec_depend>
  <exec_depend>corhda_trajectory</exec_depend>
  <exec_depend>corhda_fd</exec_depend>
  <exec_depend>corhda_hw_sim</exec_depend>
  <exec_depend>corhda_control</exec_depend>
  <exec_depend>corhda_eval</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-websockets</exec_depend>

  <test_depend>python3-psutil</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
