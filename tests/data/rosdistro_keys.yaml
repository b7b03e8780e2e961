# rosdep keys CORHDA declares that ros/rosdistro defines, each checked in its repository at the commit
# below: system keys in rosdep/python.yaml, ROS packages released in jazzy/distribution.yaml. Keys
# rosdistro does not define (daqp, quadprog, distributed, backports.zstd, foxglove-sdk) are in
# rosdep/corhda.yaml.
rosdistro_commit: 8468e88ccd523427f9131e39d2af0938f1c298b2   # 2026-08-22
system_keys:
  - python3-matplotlib
  - python3-numba
  - python3-numpy
  - python3-psutil
  - python3-pyads-pip
  - python3-pytest
  - python3-qpsolvers-pip
  - python3-rosbags-pip
  - python3-ruamel.yaml
  - python3-scipy
  - python3-websockets
  - python3-yaml
jazzy_packages:
  - ament_cmake
  - ament_index_python
  - builtin_interfaces
  - diagnostic_msgs
  - geometry_msgs
  - launch
  - launch_ros
  - lifecycle_msgs
  - rcl_interfaces
  - rclpy
  - rosgraph_msgs
  - rosidl_adapter
  - rosidl_default_generators
  - rosidl_default_runtime
  - std_msgs
  - std_srvs
  - tf2_msgs
  - urdfdom             # check_urdf (corhda_viz' test_urdf.py); in the venv: PyPI cmeel-urdfdom
  - urdfdom_py          # urdf_parser_py, released for jazzy from ros/urdf_parser_py
  - visualization_msgs
