<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>corhda_viz</name>
  <version>0.1.0</version>
  <description>CORHDA visualisation: TF and RViz markers of the running robot, the frame's and the EE's URDFs, RViz config, the Foxglove live view and its layout, bag_view (a bag's scene as a PNG).</description>
  <maintainer email="corhda@example.com">CORHDA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>corhda_msgs</exec_depend>
  <exec_depend>corhda_kinematics</exec_depend>
  <exec_depend>corhda_ros</exec_depend>
  <exec_depend>corhda_bag</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>

  <test_depend>corhda_launch</test_depend>
  <test_depend>urdfdom</test_depend>
  <test_depend>urdfdom_py</test_depend>
  <test_depend>python3-yaml</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>python3-websockets</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
