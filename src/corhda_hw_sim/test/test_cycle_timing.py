"""hw_sim's drive loop says when the plant does not keep up: cycles that start more than one period
behind schedule are counted with the worst lateness, a re-anchored schedule with its slip, and the
per-tick cost is measured. Everything on a fake clock: no assertion depends on this machine's speed."""

from __future__ import annotations

import math

import pytest

from corhda_hw_sim.hw_sim_node import CycleMonitor

T = 1e-3


def test_a_cycle_more_than_one_period_behind_is_late_and_the_worst_is_kept():
    mon = CycleMonitor(T)
    for i, late_s in enumerate([0.0, 0.2e-3, 1.5e-3, 0.9e-3, 4.0e-3, 1.01e-3]):
        mon.start(late_s, i * 300_000)
    assert mon.cycles == 6 and mon.late_cycles == 3
    assert mon.max_lateness_s == pytest.approx(4.0e-3)
    w = mon.take_window()
    assert w["window_late_cycles"] == 3 and w["window_max_lateness_us"] == pytest.approx(4000.0)
    assert w["window_cycles"] == 5                     # the cost is measured from the second start on
    assert w["tick_cpu_p50_us"] == pytest.approx(300.0) and w["tick_cpu_max_us"] == pytest.approx(300.0)
    # the next window starts empty; the run totals stay
    mon.start(0.0, 6 * 300_000)
    w = mon.take_window()
    assert w["window_late_cycles"] == 0 and w["window_max_lateness_us"] == 0.0 and w["window_cycles"] == 1
    r = mon.run_stats()
    assert r["late_cycles"] == 3 and r["max_lateness_us"] == pytest.approx(4000.0)
    assert r["tick_cpu_mean_us"] == pytest.approx(300.0)
    assert 300.0 <= r["tick_cpu_p50_us"] <= 302.0 and 300.0 <= r["tick_cpu_max_us"] <= 302.0


def test_run_quantiles_survive_full_windows_and_a_pause_measures_no_gap():
    mon = CycleMonitor(T, window=16)
    cpu = 0
    for i in range(200):                               # 199 costs: 100 us, every 10th 900 us
        mon.start(0.0, cpu)
        cpu += 900_000 if i % 10 == 9 else 100_000
        mon.done(50e-6)
    mon.pause()
    cpu += 10**9                                       # a second deactivated: not a tick's cost
    mon.start(0.0, cpu)
    r = mon.run_stats()
    assert r["cycles"] == 201
    assert 100.0 <= r["tick_cpu_p50_us"] <= 102.0 and 900.0 <= r["tick_cpu_p99_us"] <= 902.0
    assert 900.0 <= r["tick_cpu_max_us"] <= 902.0
    assert 50.0 <= r["tick_busy_p50_us"] <= 52.0
    assert r["tick_cpu_mean_us"] == pytest.approx((180 * 100 + 19 * 900) / 199)


def test_nothing_measured_gives_nan_not_an_error():
    mon = CycleMonitor(T)
    w, r = mon.take_window(), mon.run_stats()
    assert math.isnan(w["tick_cpu_p50_us"]) and math.isnan(r["tick_cpu_p99_us"]) and math.isnan(r["tick_cpu_mean_us"])
    assert r["late_cycles"] == 0 and r["clock_slip_ms"] == 0.0


# -- the realtime loop itself, on a fake clock ---------------------------------------------------
class _FakeClock:
    def __init__(self) -> None:
        self.t = 1000.0
        self.cpu_ns = 0

    def __call__(self) -> float:
        return self.t

    def cpu(self) -> int:
        self.cpu_ns += 250_000                         # every cycle costs the loop thread 250 us
        return self.cpu_ns


class _Executor:
    """Waits by advancing the fake clock; before the cycle of a tick in ``stalls`` the process
    loses the CPU for that long (as if preempted). The first spin configures and activates the
    node (the launcher does that while the loop waits for activation)."""

    def __init__(self, clock: _FakeClock, node, stalls: dict[int, float]) -> None:
        self.clock, self.node, self.stalls = clock, node, dict(stalls)
        self.zero_spins = 0                            # turns given without waiting (cycles behind schedule)

    def spin_once(self, timeout_sec: float | None = None) -> None:
        if self.clock.t > 1010.0:
            raise RuntimeError("the loop did not stop within 10 s of fake time")
        if not self.node._active:
            self.node.trigger_configure()
            self.node.trigger_activate()
            self.node._simulate_cycle = _slow(self.clock, self.node._simulate_cycle)
            return
        if timeout_sec:
            self.clock.t += timeout_sec
            stall = self.stalls.pop(int(self.node.state.tick), 0.0)
            self.clock.t += stall
        else:
            self.zero_spins += 1


def _slow(clock: _FakeClock, work):
    def simulate():                                  # every cycle's work takes 0.2 ms of the clock
        clock.t += 0.2e-3
        return work()
    return simulate


def _run_loop(ros_context, stalls: dict[int, float], ticks: int):
    from rclpy.parameter import Parameter

    from corhda_hw_sim.hw_sim_node import HwSimNode

    ctx, _ = ros_context
    # unconfigured when the loop starts, as under the launcher: the executor configures and activates
    node = HwSimNode(context=ctx, parameter_overrides=[Parameter("mode", value="realtime")])
    try:
        clock = _FakeClock()
        node._wall, node._thread_cpu = clock, clock.cpu
        # the plant's first tick is 0 (the profile's reset); the stalls and the stop count from there
        ex = _Executor(clock, node, stalls)
        node.spin_realtime(ex, lambda: node._active and node.state.tick >= ticks)
        node.zero_spins = ex.zero_spins
        return node, node._diagnostic_status(), node.summary()
    finally:
        node.destroy_node()


@pytest.mark.ros
def test_a_preempted_plant_counts_its_late_cycles_and_a_far_behind_one_its_slip(ros_context):
    # 5.5 ms lost before the cycle of tick 20: it starts 5.5 ms late; the catch-up cycles run back to
    # back (0.2 ms each), 4.7, 3.9, 3.1, 2.3, 1.5 ms late, then 0.7 ms (not late): 6 late cycles.
    # 80 ms lost before tick 60 (> 50 periods): that cycle is late and the schedule is moved to now.
    node, (level, message, values), summary = _run_loop(ros_context, {20: 5.5e-3, 60: 80e-3}, 100)
    mon = node.cycle_monitor
    assert mon.late_cycles == 7 and node.sim_overruns == 1 and mon.reanchors == 1
    assert mon.max_lateness_s == pytest.approx(80e-3, abs=1e-6)
    assert mon.slip_s == pytest.approx(80e-3, abs=1e-6)
    assert values["late_cycles"] == "7" and values["max_lateness_us"] == "80000"
    assert values["clock_slip_ms"] == "80.0" and values["sim_overruns"] == "1"
    assert values["window_late_cycles"] == "7" and "behind its schedule: 7 cycles" in message
    assert 250.0 <= float(values["tick_cpu_p50_us"]) <= 252.0
    assert float(values["tick_busy_p50_us"]) == pytest.approx(200.0, abs=1.0)
    assert "late_cycles=7 " in summary and "max_lateness_us=80000 " in summary and "clock_slip_ms=80.0" in summary
    # the cycles run back to back after the first stall (21..26: 4.7 ms late down to 0.7 ms) each give the
    # executor one turn without waiting (paths, services; composed: the controller answers the states)
    assert node.zero_spins == 6


@pytest.mark.ros
def test_a_plant_on_schedule_reports_no_lateness(ros_context):
    node, (level, message, values), summary = _run_loop(ros_context, {}, 50)
    assert node.cycle_monitor.late_cycles == 0 and node.cycle_monitor.cycles >= 50 and node.zero_spins == 0
    assert values["late_cycles"] == "0" and values["clock_slip_ms"] == "0.0" and "behind" not in message
    assert "late_cycles=0 " in summary
