"""Test peer: answers every DriveCommand with a DriveState built from it (a loop-back drive)."""

from __future__ import annotations

import sys

import rclpy
from corhda_msgs.msg import DriveCommand, DriveState
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from corhda_ros import ros_contract as rc
from corhda_ros.ros_qos import qos_for


class DriveEcho(Node):
    def __init__(self) -> None:
        super().__init__("drive_echo")
        self.pub = self.create_publisher(DriveState, rc.DRIVE_STATE.name, qos_for(rc.DRIVE_STATE))
        self.sub = self.create_subscription(DriveCommand, rc.DRIVE_COMMAND.name, self.on_cmd,
                                            qos_for(rc.DRIVE_COMMAND))

    def on_cmd(self, cmd: DriveCommand) -> None:
        st = DriveState()
        st.header = cmd.header
        st.tick = cmd.tick
        st.epoch = cmd.epoch
        st.num_cables = cmd.num_cables
        st.position_counts = list(cmd.position_counts)
        st.following_error_counts = [int(v) for v in cmd.velocity_ff_counts_per_s]
        st.torque_nm = [float(p) * 1e-6 for p in cmd.position_counts]
        st.velocity_counts_per_s = list(cmd.velocity_ff_counts_per_s)
        st.status_word = [DriveState.STATUS_ENABLED if cmd.enable else DriveState.STATUS_BRAKE_ENGAGED] * cmd.num_cables
        self.pub.publish(st)


def main() -> int:
    rclpy.init()
    node = DriveEcho()
    print("drive_echo ready", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
