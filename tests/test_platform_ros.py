"""S1 platform evidence through real DDS: a message round trip between two processes on an
isolated domain, and `ros2 run` of a workspace executable with --ros-args parameters and SIGINT."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from corhda_launch.launch_env import ros_env, wait_until
from corhda_ros import ros_contract as rc
from corhda_testing.helpers import stop_process

pytestmark = pytest.mark.ros
HERE = Path(__file__).resolve().parent


def _spawn(cmd: list[str], domain: int) -> subprocess.Popen:
    return subprocess.Popen(cmd, env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _stop(proc: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 10.0) -> tuple[int, str]:
    return stop_process(proc, sig, timeout)


def test_drive_message_round_trip_between_processes(ros_context):
    import rclpy
    from corhda_msgs.msg import DriveCommand, DriveState
    from rclpy.executors import SingleThreadedExecutor

    from corhda_ros.ros_qos import qos_for

    ctx, domain = ros_context
    peer = _spawn([sys.executable, str(HERE / "support" / "drive_echo.py")], domain)
    try:
        node = rclpy.create_node("roundtrip_test", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        got: dict[int, DriveState] = {}
        sub = node.create_subscription(DriveState, rc.DRIVE_STATE.name, lambda m: got.__setitem__(m.tick, m),
                                       qos_for(rc.DRIVE_STATE))
        pub = node.create_publisher(DriveCommand, rc.DRIVE_COMMAND.name, qos_for(rc.DRIVE_COMMAND))
        spin = lambda: ex.spin_once(timeout_sec=0.02)  # noqa: E731
        assert wait_until(lambda: pub.get_subscription_count() > 0 and sub.get_publisher_count() > 0,
                          30.0, spin), "peer never matched"
        wait_until(lambda: False, 0.5, spin)  # matched both ways; let reliable delivery settle (platform notes)
        rng = np.random.default_rng(3)
        sent = {}
        for tick in range(1, 21):
            cmd = DriveCommand()
            cmd.tick = tick
            cmd.enable = tick % 2 == 0
            cmd.num_cables = 8
            cmd.position_counts = [int(x) for x in rng.integers(-2**40, 2**40, 8)]
            cmd.velocity_ff_counts_per_s = [float(x) for x in rng.uniform(-4e7, 4e7, 8)]
            sent[tick] = cmd
            pub.publish(cmd)
            spin()
        assert wait_until(lambda: len(got) == 20, 10.0, spin), f"only {len(got)} of 20 states came back"
        for tick, cmd in sent.items():
            st = got[tick]
            assert list(st.position_counts) == list(cmd.position_counts)  # int64 survives exactly
            np.testing.assert_array_equal(st.velocity_counts_per_s, cmd.velocity_ff_counts_per_s)
            assert list(st.following_error_counts) == [int(v) for v in cmd.velocity_ff_counts_per_s]
            want = DriveState.STATUS_ENABLED if cmd.enable else DriveState.STATUS_BRAKE_ENGAGED
            assert list(st.status_word) == [want] * 8
        ex.remove_node(node)
        node.destroy_node()
    finally:
        code, out = _stop(peer)
    assert code == 0, out


def test_ros2_run_passes_parameters_and_exits_on_sigint(ros_context):
    """`ros2 run corhda_vision pick_pose_publisher --ros-args -r __ns:=/corhda -p seed:=...` through the
    fallback (the topics are relative: the namespace makes them /corhda/...)."""
    import shutil

    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.executors import SingleThreadedExecutor

    from corhda_kinematics.robot import load_robot
    from corhda_ros.ros_qos import qos_for
    from corhda_vision.vision import sample_pick_poses

    ros2 = shutil.which("ros2")
    assert ros2, "no ros2 command on PATH (tools/setup.sh writes the fallback)"
    ctx, domain = ros_context
    node = rclpy.create_node("ros2_run_test", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    poses: list[PoseStamped] = []
    proc = _spawn([ros2, "run", "corhda_vision", "pick_pose_publisher", "--ros-args", "-r", "__ns:=/corhda",
                   "-p", "seed:=7", "-p", "count:=3", "-p", "rate_per_min:=1200.0",
                   "-p", "start_delay_s:=0.2", "-p", "frame_id:=test_frame"], domain)
    try:
        spin = lambda: ex.spin_once(timeout_sec=0.02)  # noqa: E731
        # Subscribe late on purpose: the publisher exists, and its whole schedule (0.2 s + 3 x 50 ms)
        # would be over before we match if it did not wait for a matched subscriber (volatile topic).
        assert wait_until(lambda: node.count_publishers(rc.PICK_POSES.name) > 0, 30.0, spin), "no publisher"
        time.sleep(1.0)
        sub = node.create_subscription(PoseStamped, rc.PICK_POSES.name, poses.append, qos_for(rc.PICK_POSES))
        assert wait_until(lambda: len(poses) >= 3, 30.0, spin), f"got {len(poses)} poses"
        time.sleep(0.3)
        spin()
    finally:
        code, out = _stop(proc)
    assert sub is not None
    assert code == 0, out
    assert "published=3" in out, out
    want = sample_pick_poses(load_robot("corhda"), 3, seed=7)
    for k, msg in enumerate(poses[:3]):
        assert msg.header.frame_id == "test_frame"
        got = [msg.pose.position.x, msg.pose.position.y, msg.pose.position.z]
        np.testing.assert_allclose(got, want.positions_m[k], atol=1e-12)
    assert len(poses) == 3
    ex.remove_node(node)
    node.destroy_node()


def test_ros2_run_reports_unknown_executable(ros_domain):
    import shutil

    out = subprocess.run([shutil.which("ros2"), "run", "corhda_vision", "no_such_exe"], env=ros_env(ros_domain),
                         capture_output=True, text=True, timeout=30)
    assert out.returncode != 0
    assert "no executable 'no_such_exe'" in out.stderr and "pick_pose_publisher" in out.stderr
