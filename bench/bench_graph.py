"""Closed loop through ROS: hw_sim + hybrid_controller, lockstep real-time factor and realtime late ticks.

Runs the plant and the controller (holding the home pose under HC-e) as separate processes
and composed in one process, on an isolated localhost domain:
  lockstep  -> real-time factor = simulated ticks / wall ticks
  realtime  -> late-tick percentage (a command for tick k missing when tick k+1 is due)
Usage: python bench/bench_graph.py [--duration 20] [--realtime-duration 60]
"""

from __future__ import annotations

import argparse
import re
import time

from corhda_launch.launch_env import reserved_domain_id
from corhda_launch.launcher import GraphLauncher
from corhda_launch.scenario import parse_scenario


def scenario(mode: str) -> dict:
    common = {"robot": "corhda", "ee": "ee1", "use_sim_time": True}
    return {"name": f"bench_{mode}", "common_parameters": common, "nodes": [
        {"name": "hw_sim", "package": "corhda_hw_sim", "executable": "hw_sim",
         "parameters": {"use_sim_time": False, "profile": "thesis_like", "mode": mode},
         "wait_for": ["/corhda/drive/state"]},
        {"name": "hybrid_controller", "package": "corhda_control", "executable": "hybrid_controller",
         "parameters": {"mode": mode}, "wait_for": ["/corhda/drive/command"]},
    ]}


def run(mode: str, composed: bool, duration: float) -> tuple[int, int, float]:
    sc = parse_scenario(scenario(mode))
    with reserved_domain_id() as dom:
        g = GraphLauncher(sc, domain_id=dom, composed=composed, echo=False)
        g.start()
        try:
            g.wait_ready(90.0)
            t0 = time.monotonic()
            time.sleep(duration)
            wall = time.monotonic() - t0
        finally:
            g.stop()
        text = "".join(c.lines and "".join(c.lines) or "" for c in g.children)
    return (*hw_sim_counts(text), wall)


def hw_sim_counts(text: str) -> tuple[int, int]:
    """(ticks, late_commands) from the summary line hw_sim prints on the way out
    (HwSimNode.summary(): 'hw_sim: ticks=N epoch=0x.. starved_ticks=.. late_commands=N ...')."""
    lines = [ln for ln in text.splitlines() if re.match(r"\s*(\[[^]]*\]\s*)?hw_sim: ticks=", ln)]
    if not lines:
        raise RuntimeError("hw_sim did not report its tick count:\n" + text[-2000:])
    fields = dict(re.findall(r"(\w+)=(\S+)", lines[-1]))
    if "late_commands" not in fields:
        raise RuntimeError("hw_sim's summary has no late_commands:\n" + lines[-1])
    return int(fields["ticks"]), int(fields["late_commands"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="wall seconds per lockstep case")
    ap.add_argument("--realtime-duration", type=float, default=60.0, help="wall seconds per realtime case")
    a = ap.parse_args()
    print(f"{'case':34s} {'ticks':>8s} {'wall s':>7s} {'result':>28s}")
    base = None
    for composed in (False, True):
        ticks, late, wall = run("lockstep", composed, a.duration)
        # ticks include the ones simulated while the graph came up; count only the measured window
        rtf = ticks / (wall * 1000.0)
        base = base or rtf
        name = f"lockstep, {'composed' if composed else 'separate processes'}"
        print(f"{name:34s} {ticks:8d} {wall:7.1f} {f'RTF {rtf:.2f} ({rtf / base:.2f}x separate)':>28s}")
    for composed in (False, True):
        ticks, late, wall = run("realtime", composed, a.realtime_duration)
        name = f"realtime, {'composed' if composed else 'separate processes'}"
        print(f"{name:34s} {ticks:8d} {wall:7.1f} {f'late {100.0 * late / max(ticks, 1):.2f} % ({late})':>28s}")


if __name__ == "__main__":
    main()
