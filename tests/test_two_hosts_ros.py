"""Across hosts: the realtime graph with hw_sim in one network namespace and every other process
(nodes, recorder, demo monitor) in another, joined by a veth pair this test creates.

DDS discovery by ROS_STATIC_PEERS only (each side names the other's veth address), localhost
discovery range, user data on each side's own veth address (the project's Fast DDS profile,
corhda_ros/transport.py, written for that address: the loopback default would not reach the other
namespace): the only addresses in use are the two of the veth pair, inside the namespaces. The
test needs root (`ip netns`); where namespaces are refused it says so and skips.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from corhda_launch.launch_env import ros_env
from corhda_ros.ros_qos import fifo_allowed
from corhda_ros.transport import PROFILES_ENV, profile_xml
from corhda_testing.helpers import realtime_run_problems

pytestmark = [
    pytest.mark.ros, pytest.mark.slow,
    # the demo runs hw_sim and the controller under SCHED_FIFO where the OS allows it (root, which
    # `ip netns` needs too); without it the realtime graph depends on the machine's load
    pytest.mark.skipif(not fifo_allowed(), reason="SCHED_FIFO is not allowed here (root or RLIMIT_RTPRIO): the "
                                                  "realtime graph without it depends on the machine's load "
                                                  "(docs/realtime.md, Status)"),
]
ROOT = Path(__file__).resolve().parents[1]


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)


@pytest.fixture
def two_hosts():
    """Two network namespaces joined by a veth pair: ((ns_a, addr_a, dev_a), (ns_b, addr_b, dev_b))."""
    if shutil.which("ip") is None:
        pytest.skip("iproute2 `ip` not found: cannot create network namespaces")
    tag = f"{os.getpid() % 100000}"
    octet = os.getpid() % 60 * 4          # a /30 of 10.213.x.0/24 per test process
    a, b = (f"corhda{tag}a", f"10.213.{octet // 256 + 7}.{octet % 256 + 1}", f"cva{tag}"), \
        (f"corhda{tag}b", f"10.213.{octet // 256 + 7}.{octet % 256 + 2}", f"cvb{tag}")
    steps = [("netns", "add", a[0]), ("netns", "add", b[0]),
             ("link", "add", a[2], "type", "veth", "peer", "name", b[2]),
             ("link", "set", a[2], "netns", a[0]), ("link", "set", b[2], "netns", b[0])]
    for ns, addr, dev in (a, b):
        steps += [("-n", ns, "addr", "add", f"{addr}/30", "dev", dev), ("-n", ns, "link", "set", dev, "up"),
                  ("-n", ns, "link", "set", "lo", "up")]
    try:
        for st in steps:
            r = _ip(*st)
            if r.returncode != 0:
                pytest.skip(f"network namespaces refused here (ip {' '.join(st)}: {r.stderr.strip()})")
        yield a, b
    finally:
        for ns in (a[0], b[0]):
            _ip("netns", "del", ns)


def _veth_bytes(ns: str, dev: str) -> int:
    r = _ip("-n", ns, "-s", "-j", "link", "show", "dev", dev)
    stats = json.loads(r.stdout)[0]["stats64"]
    return int(stats["rx"]["bytes"]) + int(stats["tx"]["bytes"])


def test_realtime_graph_across_two_hosts(two_hosts, tmp_path):
    (ns_a, addr_a, dev_a), (ns_b, addr_b, dev_b) = two_hosts
    profiles = {}
    for ns, addr in ((ns_a, addr_a), (ns_b, addr_b)):
        profiles[ns] = tmp_path / f"fastdds_{ns}.xml"
        profiles[ns].write_text(profile_xml(addr))
    sc = yaml.safe_load((ROOT / "scenarios" / "demo.yaml").read_text())
    for node in sc["nodes"]:
        if node["name"] == "hw_sim":
            node["prefix"] = ["ip", "netns", "exec", ns_a]
            node["env"] = {"ROS_STATIC_PEERS": addr_b,       # host A knows host B
                           PROFILES_ENV: str(profiles[ns_a])}
    scenario = tmp_path / "two_hosts.yaml"
    scenario.write_text(yaml.safe_dump(sc))
    env = ros_env(0)
    env.pop("ROS_DOMAIN_ID")                 # the demo takes a free one (in namespace B)
    env.update(ROS_STATIC_PEERS=addr_a, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env[PROFILES_ENV] = str(profiles[ns_b])
    before = _veth_bytes(ns_a, dev_a)
    corhda = shutil.which("corhda") or sys.exit("no corhda on PATH")
    out = subprocess.run(["ip", "netns", "exec", ns_b, corhda, "demo", "--scenario", str(scenario), "--mode",
                          "realtime", "--picks", "2", "--rate", "40", "--cycle-time", "1.5", "--out",
                          str(tmp_path / "bag"), "--timeout", "240"],
                         env=env, capture_output=True, text=True, timeout=600)
    (tmp_path / "demo.log").write_text(out.stdout + out.stderr)
    # the demo's own lines first (how the run ended), then the tails
    said = "\n".join(ln for ln in (out.stdout + out.stderr).splitlines() if ln.startswith("[demo]"))
    log = said[-3000:] + "\n--- tails ---\n" + out.stdout[-2000:] + out.stderr[-3000:]
    # the run ends by itself: every pick done (0), or stopped on a named fault (1); never a hang or crash
    assert out.returncode in (0, 1), log
    m = re.search(r"(\d+) picks done, (\d+) rejected, (\d+) aborted", out.stdout)
    assert m, log
    done = int(m.group(1))
    fault = "" if out.returncode == 0 else next((ln for ln in (out.stdout + out.stderr).splitlines()
                                                 if "the controller stopped the robot" in ln), "")
    # every drive state and command crossed the veth pair: >= 1 kHz x ~150 B each way for seconds
    crossed = _veth_bytes(ns_a, dev_a) - before
    assert crossed > 1_000_000, f"only {crossed} bytes crossed the veth pair"
    summary = json.loads((tmp_path / "bag_report" / "summary.json").read_text())
    # what holds on any machine (every pick done and the starved share are the bench's targets)
    problems = realtime_run_problems(summary, 2, done, fault)
    assert not problems, (problems, log)
