<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>corhda_eval</name>
  <version>0.1.0</version>
  <description>CORHDA offline evaluation (no DDS): the in-process closed-loop harness, the thesis indices, bag reports and plots, the validation suite, the robustness sweep, commissioning, calibration, the stop suite.</description>
  <maintainer email="corhda@example.com">CORHDA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>corhda_kinematics</exec_depend>
  <exec_depend>corhda_drive</exec_depend>
  <exec_depend>corhda_ros</exec_depend>
  <exec_depend>corhda_bag</exec_depend>
  <exec_depend>corhda_vision</exec_depend>
  <exec_depend>corhda_fd</exec_depend>
  <exec_depend>corhda_hw_sim</exec_depend>
  <exec_depend>corhda_control</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>

  <test_depend>corhda_msgs</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
