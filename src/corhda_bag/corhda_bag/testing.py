"""What tests writing bags directly share: a DriveState of the rosbags typestore with every field set.

Test support only: no corhda_bag module imports it; no rclpy import.
"""

from __future__ import annotations


def bag_drive_state(store, tick: int, *, num_cables: int = 8, stamp_ns: int | None = None, rng=None, **fields):
    """A rosbags DriveState message with every contract field set (tests writing bags directly).

    ``rng`` (numpy Generator) fills positions, FE, torques and velocities with random values
    (else zeros); keyword arguments override any field.
    """
    import numpy as np

    from corhda_ros import ros_contract as rc

    T = store.types
    ns = int(tick) * 1_000_000 if stamp_ns is None else int(stamp_ns)
    m = num_cables
    rand = rng is not None
    values = dict(
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000,
                                                                              nanosec=ns % 1_000_000_000),
                                        frame_id=""),
        epoch=1, tick=int(tick), num_cables=m,
        position_counts=rng.integers(-2**40, 2**40, m) if rand else np.zeros(m, np.int64),
        following_error_counts=(rng.integers(-5000, 5000, m) if rand else np.zeros(m)).astype(np.int32),
        torque_nm=rng.normal(size=m) if rand else np.zeros(m),
        velocity_counts_per_s=rng.normal(size=m) * 1e6 if rand else np.zeros(m),
        status_word=np.zeros(m, np.uint16), command_source=1, command_round_trip_us=0, command_margin_us=0,
        queue_depth=0, starved_ticks=0, late_commands=0, rejected_commands=0)
    values.update(fields)
    return T[rc.DRIVE_STATE.type_name](**values)
