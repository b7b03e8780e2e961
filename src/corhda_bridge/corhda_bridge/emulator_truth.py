"""The PLC emulator's plant truth on ROS (evaluation only, as hw_sim's): sim/load_cells and
sim/ground_truth, 10 ticks per message, in the graph's namespace. A real cell has no such topics."""

from __future__ import annotations

import time

import numpy as np
import rclpy
from corhda_msgs.msg import GroundTruth, LoadCells
from rclpy.context import Context
from rclpy.node import Node

from corhda_hw_sim.plant import Plant
from corhda_ros import ros_contract as rc
from corhda_ros.msg_conv import TickBatch, fill_ground_truth_msg, fill_load_cells_msg
from corhda_ros.ros_qos import qos_for


class TruthPublisher:
    """Publishes the plant's truth of every cycle, batched; ``on_cycle`` is the emulator's callback."""

    def __init__(self, namespace: str, batch_ticks: int = 10, stamp0_ns: int | None = None,
                 period_ns: int = 1_000_000, ros_args: list[str] = ()) -> None:
        self.context = Context()
        rclpy.init(args=["plc_emulator", *ros_args], context=self.context)
        # started by a launcher: its remaps name the node and its namespace ("-": the remapped one)
        ns = {} if namespace == "-" else {"namespace": rc.node_namespace(namespace)}
        self.node = Node("plc_emulator", context=self.context, **ns)
        pub = self.node.create_publisher
        self._cells_pub = pub(LoadCells, rc.LOAD_CELLS.topic, qos_for(rc.LOAD_CELLS, writer=True))
        self._truth_pub = pub(GroundTruth, rc.GROUND_TRUTH.topic, qos_for(rc.GROUND_TRUTH, writer=True))
        self._batch = int(batch_ticks)
        self._stamp0_ns = int(1e9) if stamp0_ns is None else int(stamp0_ns)     # lockstep: hw_sim's start_time_s
        self._period_ns = int(period_ns)
        self._cells = self._truth = None
        self._msgs = (LoadCells(), GroundTruth())
        self._msgs[1].header.frame_id = rc.FIXED_FRAME
        self._plant: Plant | None = None

    def _make(self, m: int) -> None:
        self._cells = TickBatch(self._batch, {"tension_n": ((m,), np.float64), "slack": ((m,), bool)})
        self._truth = TickBatch(self._batch, {"p": ((3,), np.float64), "rot": ((3, 3), np.float64),
                                              "v": ((3,), np.float64), "wb": ((3,), np.float64),
                                              "true_tension_n": ((m,), np.float64)})

    def on_cycle(self, tick: int, plant: Plant) -> None:
        if self._cells is None:
            self._make(plant.m)
            self._plant = plant
        if not self._cells.follows(tick):
            self.flush()
        p, rot, v, wb, tensions, slack = plant.truth_rows()
        full = self._cells.append(tick, tension_n=plant.load_cells(), slack=slack)
        self._truth.append(tick, p=p, rot=rot, v=v, wb=wb, true_tension_n=tensions)
        if full:
            self.flush()

    def flush(self) -> None:
        if self._cells is None or self._cells.n == 0:
            return
        ns = self._stamp0_ns + self._cells.first_tick * self._period_ns
        cells_msg, truth_msg = self._msgs
        cells = fill_load_cells_msg(cells_msg, self._cells.first_tick, self._cells["tension_n"], self._cells["slack"])
        cells.header.stamp.sec, cells.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        tb = self._truth
        pose, twist = self._plant.truth_pose_twist(tb["p"], tb["rot"], tb["v"], tb["wb"])
        truth = fill_ground_truth_msg(truth_msg, tb.first_tick, pose, twist, tb["true_tension_n"])
        truth.header.stamp = cells.header.stamp
        self._cells_pub.publish(cells)
        self._truth_pub.publish(truth)
        self._cells.clear()
        self._truth.clear()

    def close(self) -> None:
        try:
            self.flush()
            time.sleep(0.05)
            self.node.destroy_node()
        finally:
            rclpy.shutdown(context=self.context)
