<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>corhda_drive</name>
  <version>0.1.0</version>
  <description>CORHDA drive interface: drive-state, command and path types, the status-bit table of DriveState.msg, the drive-side set-point queue and stop rules (plain Python, no ROS).</description>
  <maintainer email="corhda@example.com">CORHDA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>

  <test_depend>corhda_kinematics</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
