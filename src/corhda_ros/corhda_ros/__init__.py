"""CORHDA ROS plumbing shared by every node and tool: topic contract, message conversions, QoS, run_node."""
