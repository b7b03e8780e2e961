"""The drive interface of CORHDA: drive-state / command / path types, the one status-bit table
(DriveState.msg's), and the drive-side set-point queue and stop rules (plain Python: no rclpy)."""
