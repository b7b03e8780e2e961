"""A recorder SIGKILLed mid-recording (`ros2 bag record` in its own process, real DDS on an
isolated domain) leaves an MCAP without summary, footer or metadata.yaml; `bag reindex`
recovers every message that had reached the disk, and loses at most the newest chunk (rosbags
writes a chunk once its records exceed 1 MiB). sqlite3 loses everything (one transaction)."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
import threading

import pytest
from rosbags.rosbag2 import Reader

from corhda_bag import bag as cb
from corhda_bag.bag_reindex import MCAP_CHUNK_BYTES, MCAP_MESSAGE_OVERHEAD, complete_messages, reindex
from corhda_launch.launch_env import ros_env, wait_until
from corhda_ros import ros_contract as rc

pytestmark = pytest.mark.ros

N_MSGS = 12_000            # ~3.8 MB of DriveState records: three complete chunks and a pending one
BATCH = 500


class _Recorder:
    """`ros2 bag record -v` in a subprocess; its progress lines give the count it received."""

    def __init__(self, out, storage: str, domain: int) -> None:
        exe = shutil.which("ros2")
        cmd = [exe] if exe else [sys.executable, "-m", "corhda_ros2cli.ros2_fallback"]
        self.proc = subprocess.Popen([*cmd, "bag", "record", "-v", "-s", storage, "-o", str(out), rc.DRIVE_STATE.name],
                                     env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.received = 0
        self.log: list[str] = []
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.log.append(line)
            parts = line.split()
            if line.startswith("[bag record]") and len(parts) == 4 and parts[3] == "messages":
                self.received = int(parts[2])

    def kill(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
        code = self.proc.wait(timeout=30)
        self._thread.join(timeout=10)
        return code


def _fields(m) -> tuple:
    """A DriveState's content, comparable between rclpy and rosbags messages (CDR padding bytes
    are not: they are left uninitialised by the serializer)."""
    return (int(m.tick), int(m.late_commands), [int(v) for v in m.position_counts],
            [int(v) for v in m.following_error_counts], [float(v) for v in m.torque_nm],
            [float(v) for v in m.velocity_counts_per_s])


def _publish_all(ctx, rec: _Recorder, n: int) -> list[tuple]:
    """Publish DriveStates tick 0..n-1 in batches, each time waiting until the recorder got them;
    returns their contents and CDR sizes."""
    import rclpy
    from corhda_msgs.msg import DriveState
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message

    node = rclpy.create_node("bag_kill_pub", context=ctx)
    try:
        # reliable like the contract, deep enough that no sample is overwritten before it is acknowledged
        pub = node.create_publisher(DriveState, rc.DRIVE_STATE.name,
                                    QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=n,
                                               reliability=ReliabilityPolicy.RELIABLE))
        assert wait_until(lambda: pub.get_subscription_count() > 0, 60.0), "".join(rec.log)
        sent = []
        for k in range(n):
            m = DriveState()
            m.tick, m.num_cables, m.late_commands = k, 8, k % 7
            m.position_counts = [k * 8 + i for i in range(8)]
            m.following_error_counts = [(k + i) % 5000 for i in range(8)]
            m.torque_nm = [0.001 * k + i for i in range(8)]
            m.velocity_counts_per_s = [1e3 * i - k for i in range(8)]
            pub.publish(m)
            sent.append((_fields(m), len(serialize_message(m))))
            if (k + 1) % BATCH == 0 or k + 1 == n:
                assert wait_until(lambda k=k: rec.received >= k + 1, 120.0), (
                    f"recorder got {rec.received} of {k + 1}\n" + "".join(rec.log))
        assert rec.received == n
    finally:
        node.destroy_node()
    return sent


def test_sigkilled_mcap_recorder_is_recovered(ros_context, tmp_path):
    ctx, domain = ros_context
    out = tmp_path / "killed"
    rec = _Recorder(out, "mcap", domain)
    try:
        sent = _publish_all(ctx, rec, N_MSGS)
        assert len({size for _, size in sent}) == 1
        record_bytes = sent[0][1] + MCAP_MESSAGE_OVERHEAD
        per_chunk = MCAP_CHUNK_BYTES // record_bytes + 1     # a chunk is written once its records exceed 1 MiB
        # the writer thread drains its queue on its own; wait until all but the pending chunk is on disk
        assert wait_until(lambda: complete_messages(out / "killed.mcap") >= N_MSGS - per_chunk, 120.0)
        on_disk = complete_messages(out / "killed.mcap")
    finally:
        code = rec.kill()
    assert code == -signal.SIGKILL
    assert not (out / "metadata.yaml").exists()
    with pytest.raises(cb.BagError, match="no metadata.yaml.*reindex"):
        cb.info(out)

    summary = reindex(out)
    (rep,) = summary.files
    recovered = summary.total
    assert rep.status == "salvaged" and recovered == rep.messages
    # everything on disk before the kill is back; what is lost is at most the newest chunk
    assert on_disk <= recovered <= N_MSGS
    assert (N_MSGS - recovered) * record_bytes <= MCAP_CHUNK_BYTES, (recovered, per_chunk)
    # a gapless prefix of what the recorder received, field for field, read by two readers
    got = [_fields(m) for _, _, m in cb.read_messages(out)]
    assert got == [f for f, _ in sent[:recovered]]
    assert {len(d) for _, _, _, d in cb.read_raw(out)} == {sent[0][1]}
    store = cb.typestore()
    with Reader(out) as r:
        assert r.message_count == recovered
        assert [_fields(store.deserialize_cdr(d, c.msgtype)) for c, _, d in r.messages()] == got
    bi = cb.info(out)
    assert bi.mismatches == () and {t.name: t.count for t in bi.topics} == {rc.DRIVE_STATE.name: recovered}
    assert {t.name: t.msgtype for t in bi.topics} == {rc.DRIVE_STATE.name: rc.DRIVE_STATE.type_name}


def test_sigkilled_sqlite3_recorder_loses_its_transaction(ros_context, tmp_path):
    ctx, domain = ros_context
    out = tmp_path / "killed_sq"
    rec = _Recorder(out, "sqlite3", domain)
    try:
        _publish_all(ctx, rec, 2 * BATCH)
    finally:
        code = rec.kill()
    assert code == -signal.SIGKILL and not (out / "metadata.yaml").exists()
    summary = reindex(out)
    assert summary.storage == "sqlite3" and summary.total == 0 and summary.files[0].status == "rolled back"
    bi = cb.info(out)
    assert bi.mismatches == () and bi.message_count == 0
