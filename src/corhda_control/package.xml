<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>corhda_control</name>
  <version>0.1.0</version>
  <description>CORHDA HC-e hybrid position/force controller without load cells, with IKC, HC-f and HC-tau baselines.</description>
  <maintainer email="corhda@example.com">CORHDA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>corhda_msgs</exec_depend>
  <exec_depend>corhda_kinematics</exec_depend>
  <exec_depend>corhda_drive</exec_depend>
  <exec_depend>corhda_ros</exec_depend>
  <exec_depend>corhda_fd</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yaml</test_depend>
  <test_depend>python3-scipy</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
