<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>corhda_bridge</name>
  <version>0.1.0</version>
  <description>CORHDA servo bridge: CiA 402 drives behind a TwinCAT PLC over ADS (pyads), the drive side of the contract in place of hw_sim; a PLC emulator on pyads' ADS test server for tests.</description>
  <maintainer email="corhda@example.com">CORHDA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>corhda_msgs</exec_depend>
  <exec_depend>corhda_kinematics</exec_depend>
  <exec_depend>corhda_drive</exec_depend>
  <exec_depend>corhda_hw_sim</exec_depend>
  <exec_depend>corhda_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-pyads-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>corhda_testing</test_depend>
  <test_depend>corhda_tools</test_depend>
  <test_depend>corhda_launch</test_depend>
  <test_depend>corhda_bag</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
