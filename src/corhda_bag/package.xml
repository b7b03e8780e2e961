<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>corhda_bag</name>
  <version>0.1.0</version>
  <description>CORHDA bags: rosbag2 v9 record / play / info / reindex on rclpy + rosbags (MCAP, sqlite3), the recorder process and the `corhda bag` verbs.</description>
  <maintainer email="corhda@example.com">CORHDA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>corhda_msgs</exec_depend>
  <exec_depend>corhda_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-backports-zstd-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
