"""foxglove_snapshot: a window of a live Foxglove view's messages, rendered to one PNG.

An independent client of the live view (corhda_viz.foxglove_live, or any server speaking
foxglove-sdk's WebSocket subprotocol with ROS 2 channels): it connects with the ``websockets``
package, subscribes to the graph's ground truth and controller status, decodes each message with
rosbags from the ``ros2msg`` schema the server advertised (not from this workspace's .msg files),
collects ``--window`` seconds of their rows (ROS time of the stamps) and draws, on one time axis:

- the true tension of each cable (ground truth);
- each cable's following error, set (dashed) vs actual (solid) (controller status);
- each cable's mode per row and the controller's state (names from the schema's constants);
- the EE position (ground truth) vs the controller's reference pose (dashed), corhda frame.

Rows are 1 ms apart (the drive cycle); where the view dropped whole messages (its decimation) the
lines break, and the title says how many of the window's rows arrived.

    python -m corhda_tools.foxglove_snapshot --url ws://127.0.0.1:8765 --out live.png [--window 3]
    python -m corhda_tools.foxglove_snapshot --out live.png -- --picks 3     # starts corhda demo --foxglove 0

By default the window starts ``--lead`` seconds before the first row the controller executes a
plan (``--start now``: at the first row received). Without ``--url`` it runs ``corhda demo
--foxglove 0`` with the arguments after ``--`` (its own process group), snapshots it and stops it
with SIGINT (the demo closes its bag); SIGINT, SIGTERM and SIGHUP stop that demo too.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import signal
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from corhda_ros import ros_contract as rc
from corhda_ros.msg_conv import controller_status_from_msg, ground_truth_from_msg
from corhda_viz.foxglove_layout import COLOURS, XYZ_COLOURS
from corhda_viz.foxglove_live import SUBPROTOCOL

ROW_S = 1e-3                  # one row per drive cycle in the batched topics
OP_MESSAGE_DATA = 1           # server binary opcodes (foxglove WebSocket protocol)
OP_TIME = 2
STATUS_TYPE = "corhda_msgs/msg/ControllerStatus"
GT_TYPE = "corhda_msgs/msg/GroundTruth"
MODE_COLOURS = ("#c8c8c8", "#1f77b4", "#ff7f0e")       # position, force, blending


class SnapshotError(RuntimeError):
    """A snapshot that cannot be taken (one line)."""


# --------------------------------------------------------------------------- decoding, collecting

class ChannelDecoder:
    """CDR -> message for an advertised channel, with rosbags' types parsed from its ros2msg schema."""

    def __init__(self, channel: dict) -> None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        if (channel.get("encoding"), channel.get("schemaEncoding")) != ("cdr", "ros2msg"):
            raise SnapshotError(f"channel {channel.get('topic')}: encoding {channel.get('encoding')!r}/"
                                f"{channel.get('schemaEncoding')!r}, expected cdr/ros2msg")
        self.type_name = str(channel["schemaName"])
        self.store = get_typestore(Stores.EMPTY)
        self.store.register(get_types_from_msg(channel["schema"], self.type_name))
        self.constants = {name: value for name, _t, value in self.store.fielddefs[self.type_name][0]}

    def decode(self, data: bytes) -> object:
        return self.store.deserialize_cdr(data, self.type_name)


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@dataclass
class Snapshot:
    """The collected rows: times in s of ROS time (the stamps), cable i+1 in column i."""

    url: str
    namespace: str
    gt_t: list[np.ndarray] = field(default_factory=list)
    gt_pose: list[np.ndarray] = field(default_factory=list)
    gt_tension: list[np.ndarray] = field(default_factory=list)
    cs_t: list[np.ndarray] = field(default_factory=list)
    cs_state: list[np.ndarray] = field(default_factory=list)
    cs_mode: list[np.ndarray] = field(default_factory=list)
    cs_fe_set: list[np.ndarray] = field(default_factory=list)
    cs_fe_act: list[np.ndarray] = field(default_factory=list)
    ref_t: list[float] = field(default_factory=list)
    ref_pose: list[np.ndarray] = field(default_factory=list)
    faults: set[str] = field(default_factory=set)
    controller: str = ""
    state_names: dict[int, str] = field(default_factory=dict)
    messages: dict[str, int] = field(default_factory=dict)     # received per topic (the whole connection)
    start_s: float | None = None                               # window start (ROS time)
    window_s: float = 0.0

    def add_ground_truth(self, msg) -> None:
        b = ground_truth_from_msg(msg, int(msg.num_cables))
        self.gt_t.append(_stamp_s(msg) + ROW_S * np.arange(len(b.ticks)))
        self.gt_pose.append(b.pose)
        self.gt_tension.append(b.true_tension_n)

    def add_status(self, msg) -> None:
        b = controller_status_from_msg(msg, int(msg.num_cables))
        if b.num_ticks == 0:                 # a state event between ticks: no rows
            return
        t = _stamp_s(msg) + ROW_S * np.arange(b.num_ticks)
        self.cs_t.append(t)
        self.cs_state.append(b.rows["row_state"].astype(int))
        self.cs_mode.append(b.rows["mode"].astype(int))
        self.cs_fe_set.append(b.rows["fe_set_counts"])
        self.cs_fe_act.append(b.rows["fe_actual_counts"].astype(float))
        self.ref_t.append(float(t[-1]))      # the reference after the last row
        self.ref_pose.append(np.asarray(msg.reference_pose, float))
        self.faults |= set(b.faults)
        self.controller = b.controller

    def arrays(self) -> dict[str, np.ndarray]:
        """Every series concatenated in time order and cut to the window."""
        def cat(parts: list, width: int | None = None) -> np.ndarray:
            if parts:
                return np.concatenate(parts)
            return np.zeros((0, width)) if width else np.zeros(0)

        out: dict[str, np.ndarray] = {}
        for prefix, keys in (("gt", ("pose", "tension")), ("cs", ("state", "mode", "fe_set", "fe_act")),
                             ("ref", ("pose",))):
            t = np.asarray(cat(getattr(self, f"{prefix}_t")) if prefix != "ref" else self.ref_t, float)
            order = np.argsort(t, kind="stable")
            keep = order[self._inside(t[order])]
            out[f"{prefix}_t"] = t[keep]
            for k in keys:
                parts = getattr(self, f"{prefix}_{k}")
                a = np.asarray(parts) if prefix == "ref" else cat(parts)
                out[f"{prefix}_{k}"] = a[keep] if len(a) else a
        return out

    def _inside(self, t: np.ndarray) -> np.ndarray:
        if self.start_s is None:
            return np.zeros(len(t), bool)
        return (t >= self.start_s - ROW_S / 2) & (t < self.start_s + self.window_s - ROW_S / 2)


class Collector:
    """Feeds decoded messages into a Snapshot; knows when the window is full."""

    def __init__(self, snap: Snapshot, window_s: float, start: str, lead_s: float) -> None:
        self.snap, self.start, self.lead_s = snap, start, lead_s
        snap.window_s = window_s
        self.newest = {"gt": -np.inf, "cs": -np.inf}
        self._executing: int | None = None

    def on_message(self, kind: str, msg, constants: dict[str, int]) -> None:
        s = self.snap
        if kind == "cs":
            if not s.state_names:
                s.state_names = {v: k[len("STATE_"):].lower() for k, v in constants.items() if k.startswith("STATE_")}
                self._executing = constants.get("STATE_EXECUTING")
            s.add_status(msg)
            if s.cs_t and len(s.cs_t[-1]):
                self.newest["cs"] = max(self.newest["cs"], float(s.cs_t[-1][-1]))
                if s.start_s is None:
                    rows = s.cs_t[-1]
                    if self.start == "now":
                        s.start_s = float(rows[0])
                    elif self._executing is not None and np.any(s.cs_state[-1] == self._executing):
                        s.start_s = float(rows[np.argmax(s.cs_state[-1] == self._executing)]) - self.lead_s
        else:
            s.add_ground_truth(msg)
            self.newest["gt"] = max(self.newest["gt"], float(s.gt_t[-1][-1]))
        if s.start_s is None:            # waiting for the start: keep the last lead's worth only
            horizon = max(self.newest.values()) - self.lead_s - 1.0
            for name in ("gt", "cs"):
                ts = getattr(s, f"{name}_t")
                while len(ts) > 1 and ts[0][-1] < horizon:
                    for attr in [a for a in vars(s) if a.startswith(name + "_")]:
                        del getattr(s, attr)[0]
                    if name == "cs":
                        del s.ref_t[0], s.ref_pose[0]

    def full(self) -> bool:
        s = self.snap
        return s.start_s is not None and min(self.newest.values()) >= s.start_s + s.window_s


async def collect(url: str, namespace: str = rc.DEFAULT_NAMESPACE, window_s: float = 3.0, start: str = "executing",
                  lead_s: float = 0.3, timeout_s: float = 300.0) -> Snapshot:
    """Connect to ``url``, subscribe to the namespace's ground truth and controller status and
    collect until the window is full (or the server closes: a shorter window, which the title says)."""
    import websockets

    topics = {rc.GROUND_TRUTH.in_namespace(namespace): "gt", rc.CONTROLLER_STATUS.in_namespace(namespace): "cs"}
    snap = Snapshot(url=url, namespace=namespace)
    coll = Collector(snap, window_s, start, lead_s)
    subs: dict[int, tuple[str, str, ChannelDecoder]] = {}
    deadline = time.monotonic() + timeout_s
    try:
        async with websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=30) as ws:
            while not coll.full():
                left = deadline - time.monotonic()
                if left <= 0:
                    raise SnapshotError(f"{url}: the window was not full after {timeout_s:g} s (rows up to "
                                        f"{_fmt_newest(coll)}; window start {snap.start_s})")
                try:
                    msg = await asyncio.wait_for(ws.recv(), left)
                except websockets.ConnectionClosed:
                    break
                except TimeoutError:
                    continue
                if isinstance(msg, str):
                    j = json.loads(msg)
                    if j.get("op") == "advertise":
                        new = []
                        for ch in j["channels"]:
                            if ch["topic"] in topics and ch["topic"] not in {t for t, _, _ in subs.values()}:
                                sub_id = len(subs) + 1
                                subs[sub_id] = (ch["topic"], topics[ch["topic"]], ChannelDecoder(ch))
                                new.append({"id": sub_id, "channelId": ch["id"]})
                        if new:
                            await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                elif msg and msg[0] == OP_MESSAGE_DATA:
                    sub_id, _log_time = struct.unpack_from("<IQ", msg, 1)
                    if sub_id in subs:
                        topic, kind, dec = subs[sub_id]
                        coll.on_message(kind, dec.decode(bytes(msg[13:])), dec.constants)
                        snap.messages[topic] = snap.messages.get(topic, 0) + 1
    except OSError as exc:
        raise SnapshotError(f"{url}: cannot connect ({exc})") from exc
    if snap.start_s is None:
        what = "executing a plan " if start == "executing" else ""
        got = sorted(t for t, _, _ in subs.values()) or "none"
        raise SnapshotError(f"{url}: no controller status row {what}arrived (channels {got} of {sorted(topics)})")
    return snap


def _fmt_newest(coll: Collector) -> str:
    return ", ".join(f"{k} {v:.3f} s" for k, v in coll.newest.items())


# --------------------------------------------------------------------------- rendering

def _broken(t: np.ndarray, y: np.ndarray, max_gap_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) with a NaN row wherever consecutive samples are more than ``max_gap_s`` apart."""
    if len(t) < 2:
        return t, y
    cut = np.nonzero(np.diff(t) > max_gap_s)[0] + 1
    nan = np.full((len(cut), *y.shape[1:]), np.nan)
    return np.insert(t.astype(float), cut, np.nan), np.insert(y.astype(float), cut, nan, axis=0)


def _dense(t: np.ndarray, values: np.ndarray, start_s: float, n: int) -> np.ndarray:
    """Rows on the window's 1 ms grid (NaN where none arrived)."""
    out = np.full((n, values.shape[1]), np.nan)
    k = np.rint((t - start_s) / ROW_S).astype(int)
    ok = (k >= 0) & (k < n)
    out[k[ok]] = values[ok]
    return out


def render(snap: Snapshot, out: str | os.PathLike[str]):
    """Draw the window into ``out`` (PNG); returns the matplotlib figure (closed) for inspection."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    a = snap.arrays()
    t0 = snap.start_s or 0.0
    n_rows = int(round(snap.window_s / ROW_S))
    gap = 1.5 * ROW_S
    fig, ax = plt.subplots(5, 1, figsize=(11, 13), sharex=True,
                           gridspec_kw={"height_ratios": [3, 3, 1.6, 1.0, 3]})
    m = a["gt_tension"].shape[1] if a["gt_tension"].size else (a["cs_mode"].shape[1] if a["cs_mode"].size else 8)
    colours = [COLOURS[i % len(COLOURS)] for i in range(m)]

    t, y = _broken(a["gt_t"] - t0, a["gt_tension"], gap)
    for i in range(y.shape[1] if y.ndim == 2 else 0):
        ax[0].plot(t, y[:, i], color=colours[i], lw=1.0, label=f"{i + 1}")
    ax[0].set_ylabel("true tension [N]")
    ax[0].set_title("Cable tensions (sim/ground_truth)", fontsize=9, loc="left")
    ax[0].legend(ncol=m, fontsize=7, title="cable", title_fontsize=7, loc="upper right")

    t, fs = _broken(a["cs_t"] - t0, a["cs_fe_set"], gap)
    _, fa = _broken(a["cs_t"] - t0, a["cs_fe_act"], gap)
    for i in range(fs.shape[1] if fs.ndim == 2 else 0):
        ax[1].plot(t, fs[:, i], color=colours[i], lw=1.0, ls="--")
        ax[1].plot(t, fa[:, i], color=colours[i], lw=0.9)
    ax[1].set_ylabel("following error [counts]")
    ax[1].set_title("Following error per cable: set (dashed) vs actual (solid) (controller/status)", fontsize=9,
                    loc="left")

    if a["cs_mode"].size:
        modes = _dense(a["cs_t"], a["cs_mode"], t0, n_rows)
        ax[2].imshow(np.ma.masked_invalid(modes.T), aspect="auto", interpolation="nearest", origin="lower",
                     cmap=ListedColormap(MODE_COLOURS), vmin=-0.5, vmax=2.5,
                     extent=(-ROW_S / 2, snap.window_s - ROW_S / 2, 0.5, m + 0.5))
    ax[2].set_yticks(range(1, m + 1))
    ax[2].tick_params(axis="y", labelsize=7)
    ax[2].set_ylabel("cable")
    ax[2].legend(handles=[Patch(color=c, label=n) for c, n in zip(MODE_COLOURS, ("position", "force", "blending"),
                                                                   strict=True)],
                 fontsize=7, ncol=3, loc="upper right")
    ax[2].set_title("Cable modes (controller/status)", fontsize=9, loc="left")

    t, st = _broken(a["cs_t"] - t0, a["cs_state"][:, None] if a["cs_state"].size else np.zeros((0, 1)), gap)
    ax[3].step(t, st[:, 0] if st.size else st, where="post", color="k", lw=1.0)
    names = snap.state_names or {}
    ax[3].set_yticks(sorted(names), [names[k] for k in sorted(names)], fontsize=7)
    ax[3].set_title("Controller state", fontsize=9, loc="left")

    t, p = _broken(a["gt_t"] - t0, a["gt_pose"][:, :3] * 1e3 if a["gt_pose"].size else np.zeros((0, 3)), gap)
    tr, r = _broken(a["ref_t"] - t0, a["ref_pose"][:, :3] * 1e3 if a["ref_pose"].size else np.zeros((0, 3)), 0.05)
    for j, axis in enumerate("xyz"):
        ax[4].plot(t, p[:, j], color=XYZ_COLOURS[j], lw=1.1, label=f"EE {axis}")
        ax[4].plot(tr, r[:, j], color=XYZ_COLOURS[j], lw=1.0, ls="--", label=f"reference {axis}")
    ax[4].set_ylabel("position [mm]")
    ax[4].set_title("EE (ground truth, solid) vs the controller's reference pose (dashed), corhda frame",
                    fontsize=9, loc="left")
    ax[4].legend(ncol=6, fontsize=7, loc="upper right")
    ax[4].set_xlabel(f"ROS time - {t0:.3f} s [s]")
    ax[4].set_xlim(0.0, snap.window_s)
    for x in ax:
        x.grid(alpha=0.3)

    got_gt = len(np.unique(np.rint(a["gt_t"] / ROW_S)))
    got_cs = len(np.unique(np.rint(a["cs_t"] / ROW_S)))
    faults = f"; faults: {', '.join(sorted(snap.faults))}" if snap.faults else "; no faults"
    fig.suptitle(f"Live view {snap.url} ({snap.namespace}, {snap.controller or 'controller ?'}): "
                 f"{snap.window_s:g} s of ROS time\nrows received: ground truth {got_gt}/{n_rows}, "
                 f"controller status {got_cs}/{n_rows}{faults}", fontsize=10)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return fig


# --------------------------------------------------------------------------- a demo of its own

class Demo:
    """`corhda demo --foxglove 0 ARGS` in its own process group; stop() sends SIGINT and waits."""

    def __init__(self, args: list[str], env: dict[str, str] | None = None, cwd: str | None = None) -> None:
        from corhda_ros.process import die_with_parent

        self.lines: list[str] = []
        self.proc = subprocess.Popen([sys.executable, "-m", "corhda_tools.cli", "demo", "--foxglove", "0", *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     env={**(env or os.environ), "PYTHONUNBUFFERED": "1"}, cwd=cwd,
                                     start_new_session=True, preexec_fn=die_with_parent)
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for ln in self.proc.stdout:
            self.lines.append(ln)

    def wait_for(self, pattern: str, timeout_s: float) -> re.Match:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for ln in list(self.lines):
                if m := re.search(pattern, ln):
                    return m
            if self.proc.poll() is not None:
                raise SnapshotError(f"the demo ended (exit {self.proc.returncode}) before printing {pattern!r}: "
                                    + (self.lines[-1].strip() if self.lines else "no output"))
            time.sleep(0.1)
        raise SnapshotError(f"the demo printed no {pattern!r} in {timeout_s:g} s")

    def url(self, timeout_s: float = 300.0) -> str:
        return self.wait_for(r"\[demo\] live view: (ws://\S+) ", timeout_s).group(1)

    def ending(self) -> str:
        """The demo's last line (how it ended: interrupted and the bag closed, or its own end)."""
        lines = [ln.strip() for ln in self.lines if ln.startswith("[demo]")]
        return lines[-1] if lines else "no output"

    def stop(self, timeout_s: float = 300.0) -> int:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGINT)
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
            except ProcessLookupError:
                pass
        return int(self.proc.returncode)


def _on_signals(handler: Callable[[int], None]) -> dict:
    old = {}
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        old[sig] = signal.signal(sig, lambda s, _f: handler(s))
    return old


# --------------------------------------------------------------------------- CLI

def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m corhda_tools.foxglove_snapshot", description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--url", help="the live view (ws://127.0.0.1:PORT); without it: run corhda demo --foxglove 0 "
                                 "with the arguments after --")
    p.add_argument("--out", required=True, help="PNG to write")
    p.add_argument("--namespace", default=rc.DEFAULT_NAMESPACE, help="the graph's namespace (default corhda)")
    p.add_argument("--window", type=float, default=3.0, metavar="S", help="seconds of ROS time (default 3)")
    p.add_argument("--start", choices=("executing", "now"), default="executing",
                   help="window start: --lead before the first row executing a plan (default), or the first row")
    p.add_argument("--lead", type=float, default=0.3, metavar="S", help="seconds before the first executing row")
    p.add_argument("--timeout", type=float, default=300.0, metavar="S", help="wall-clock limit for the window")
    p.add_argument("--data", metavar="NPZ", help="also save the window's rows (numpy .npz: the arrays drawn)")
    p.add_argument("demo_args", nargs="*", help="(after --) arguments of corhda demo, without --url")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if not 0.01 <= args.window <= 60.0:
        print(f"foxglove_snapshot: --window {args.window:g}: expected 0.01..60 s", file=sys.stderr)
        return 2
    if not 0.0 <= args.lead <= args.window:
        print(f"foxglove_snapshot: --lead {args.lead:g}: expected 0..--window", file=sys.stderr)
        return 2
    if args.url and args.demo_args:
        print("foxglove_snapshot: demo arguments without a demo: give --url or the arguments, not both",
              file=sys.stderr)
        return 2
    if args.url and not re.fullmatch(r"wss?://\S+", args.url):
        print(f"foxglove_snapshot: --url {args.url!r}: expected ws://HOST:PORT", file=sys.stderr)
        return 2
    demo: Demo | None = None

    def stop(sig: int) -> None:
        if demo is not None:
            demo.stop()
        raise SystemExit(128 + sig)

    old = _on_signals(stop)
    try:
        url = args.url
        if url is None:
            demo = Demo(args.demo_args)
            url = demo.url()
            print(f"foxglove_snapshot: demo serving {url}", flush=True)
        snap = asyncio.run(collect(url, args.namespace, args.window, args.start, args.lead, args.timeout))
        render(snap, args.out)
        a = snap.arrays()
        if args.data:
            np.savez(args.data, start_s=snap.start_s, window_s=snap.window_s, **a)
        print(f"foxglove_snapshot: {args.out}: {len(a['gt_t'])} ground-truth and {len(a['cs_t'])} controller-status "
              f"rows of {args.window:g} s from ROS time {snap.start_s:.3f} s ({snap.messages})", flush=True)
        return 0
    except SnapshotError as exc:
        print(f"foxglove_snapshot: {exc}", file=sys.stderr)
        if demo is not None:
            sys.stdout.write("".join(f"  | {ln}" for ln in demo.lines[-15:]))     # what the demo said last
        return 1
    finally:
        if demo is not None:
            code = demo.stop()
            print(f"foxglove_snapshot: demo stopped (exit {code}; {demo.ending()})", flush=True)
        for sig, h in old.items():
            signal.signal(sig, h)


if __name__ == "__main__":
    sys.exit(main())
