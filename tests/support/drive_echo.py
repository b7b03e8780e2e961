"""Test peer: answers every DriveCommand with a DriveState built from it (a loop-back drive)."""

from __future__ import annotations

import sys

from corhda_msgs.msg import DriveCommand, DriveState
from rclpy.node import Node

from corhda_ros import ros_contract as rc
from corhda_ros.ros_qos import qos_for, run_node


class DriveEcho(Node):
    def __init__(self) -> None:
        super().__init__("drive_echo")
        self.pub = self.create_publisher(DriveState, rc.DRIVE_STATE.name, qos_for(rc.DRIVE_STATE))
        self.sub = self.create_subscription(DriveCommand, rc.DRIVE_COMMAND.name, self.on_cmd,
                                            qos_for(rc.DRIVE_COMMAND))
        print("drive_echo ready", flush=True)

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
    # the project's node main: a signal sets a flag the spin loop checks between callbacks (rclpy's
    # own SIGINT handling here left the peer hanging on SIGINT once in a CI run)
    return run_node(DriveEcho)


if __name__ == "__main__":
    sys.exit(main())
