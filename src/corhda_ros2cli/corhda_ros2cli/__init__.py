"""CORHDA ros2 fallback: ros2cli's verbs with its flags and output, for ROS 2 installs without ros2cli."""
