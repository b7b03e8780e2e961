"""Graph launcher (the `launch` package is not on PyPI): scenario YAML -> running node graph.

- Starts each node of a scenario as its own process (default), resolving the executable
  through the ament index exactly like `ros2 run`, with its parameters in a generated
  params file; or all nodes composed in one process (`composed: true`).
- Every node runs in the scenario's namespace (`namespace:`, default `corhda`; the topics are
  relative, so /corhda/drive/state), or the one the caller gives (two robots side by side).
- A node's parameters: its `params_file` (a bringup params file, `package/path` in that package's
  share directory, the one the launch files load), then the scenario's `common_parameters`, then its
  own `parameters`.
- A node's `prefix` (e.g. `ip netns exec ns_a`, like launch_ros's) and `env` go before its command
  and into its environment; `niceness` (0..19) starts it that much lower (no privilege needed;
  ignored when composed).
- A graph outside the default namespace runs on its own clock: every node (hw_sim, which publishes
  it, included) gets the remap rule ``/clock:=/<ns>/clock`` (ros_contract.clock_topic), so two
  lockstep graphs on one domain never take each other's sim time; in /corhda it stays /clock.
- Waits until each node is ready: its name is visible in the graph and the topics it lists
  under `wait_for` have a publisher and a subscriber.
- Forwards every child's output prefixed with the node name (and keeps per-node log files).
- Stops everything cleanly on SIGINT/SIGTERM/SIGHUP or when one node dies, reporting which and
  its exit code: SIGINT to each child's process group, then SIGTERM, then SIGKILL. Every child
  also gets PR_SET_PDEATHSIG, so even a SIGKILLed launcher leaves no node behind.

Also the fixture of the integration tests (each on its own ROS_DOMAIN_ID).

Which nodes are managed and which class composes each executable is the graph table's
(corhda_bringup/config/graph.yaml, read by corhda_launch.scenario.graph_table). The scenario model
(YAML, params files) is corhda_launch.scenario; executables
are found by corhda_launch.ament_lookup (shared with the ros2 fallback, which this does not import);
the children's environment is corhda_launch.launch_env.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import yaml

from corhda_launch.ament_lookup import PackageLookupError, resolve_executable
from corhda_launch.launch_env import ros_env, wait_until
from corhda_launch.scenario import GRAPH_TABLE, NodeSpec, Scenario, ScenarioError, table_entry
from corhda_ros import ros_contract as rc
from corhda_ros.process import die_with_parent

_OUTPUT_LOCK = threading.Lock()


def say(text: str, stream: Any = None) -> None:
    """Write one whole line (stderr by default): the children's forwarded output comes from other
    threads, and print() writes the text and its newline separately, so lines could interleave."""
    out = sys.stderr if stream is None else stream
    with _OUTPUT_LOCK:
        out.write(text + "\n")
        out.flush()


class GraphError(RuntimeError):
    pass


def managed(spec: NodeSpec) -> bool:
    """A managed (lifecycle) node, by the graph table's entry of its executable: started with autostart
    false and driven by the launcher (whatever the scenario calls the node)."""
    entry = table_entry(spec.package, spec.executable)
    return entry is not None and entry.managed


def _params_file(spec: NodeSpec, directory: Path) -> Path:
    path = directory / f"{spec.name}.params.yaml"
    # "/**": this file is given to this node only, whatever its namespace (a bare node name as key
    # would match the node in the root namespace only)
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": spec.parameters}}, sort_keys=True))
    return path


class _Child:
    def __init__(self, name: str, proc: subprocess.Popen, log_path: Path, echo: bool) -> None:
        self.name = name
        self.proc = proc
        self.lines: list[str] = []
        self._log = log_path.open("w")
        self._echo = echo
        self._thread = threading.Thread(target=self._pump, daemon=True)
        self._thread.start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)
            self._log.write(line)
            self._log.flush()
            if self._echo:
                say(f"[{self.name}] {line.rstrip(chr(10))}")
        self._log.close()

    def join(self, timeout: float = 2.0) -> None:
        self._thread.join(timeout)


class GraphLauncher:
    """Run a scenario's nodes; usable as a context manager (tests) or from the CLI."""

    def __init__(self, scenario: Scenario, domain_id: int | None = None, composed: bool | None = None,
                 log_dir: str | os.PathLike[str] | None = None, echo: bool = True,
                 extra_parameters: dict[str, dict[str, Any]] | None = None, namespace: str | None = None) -> None:
        self.scenario = scenario
        self.namespace = scenario.namespace if namespace is None else namespace
        if not _valid_namespace(self.namespace):
            raise ScenarioError(f"namespace {self.namespace!r}: use letters, digits and _ "
                                "(segments separated by /, not starting with a digit)")
        self.domain_id = int(domain_id if domain_id is not None else os.environ.get("ROS_DOMAIN_ID", "0"))
        self.composed = scenario.composed if composed is None else composed
        root = Path(os.environ.get("CORHDA_ROOT", os.getcwd()))
        stamp = time.strftime("%Y%m%d-%H%M%S")
        self.log_dir = Path(log_dir) if log_dir else root / "log" / "launch" / f"{scenario.name}-{stamp}-{os.getpid()}"
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.echo = echo
        nodes = []
        for n in scenario.nodes:
            extra = (extra_parameters or {}).get(n.name)
            if extra:
                n = replace(n, parameters={**n.parameters, **extra})
            nodes.append(n)
        self.nodes = tuple(nodes)
        self.children: list[_Child] = []
        self.exit_codes: dict[str, int] = {}
        self._stopping = False
        self._aux: set[str] = set()
        # the launcher's own rclpy participant (lifecycle calls, readiness), kept from the first use to
        # the end of stop(): a fresh one spent ~1 s discovering the graph again at each stop
        self._probe: tuple[Any, Any, Any] | None = None      # (context, node, executor)
        self._probe_lock = threading.Lock()

    # -- start ---------------------------------------------------------------------------
    def env(self) -> dict[str, str]:
        env = ros_env(self.domain_id)
        # one BLAS thread per node: the nodes' matrices are small, and BLAS workers beside a
        # SCHED_FIFO loop stall it (ros_qos.single_threaded_blas does the same at run time)
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            env.setdefault(var, "1")
        return env

    def start(self) -> None:
        env = self.env()
        if self.composed:
            odd = [n.name for n in self.nodes if n.prefix or n.env]
            if odd:
                raise GraphError(f"nodes {odd} have a prefix or env of their own: they cannot be composed")
            spec = [{"name": n.name, "class": self._class_of(n), "parameters": n.parameters,
                     "namespace": rc.node_namespace(self.namespace)} for n in self.nodes]
            spec_path = self.log_dir / "composed.json"
            spec_path.write_text(json.dumps(spec, indent=1))
            cmd = [sys.executable, "-m", "corhda_launch.composed", str(spec_path)]
            if self.clock_remap():
                # global remap rules of the process's context (rclpy.init reads sys.argv): every
                # composed node's; composed.main itself takes only the spec
                cmd = [sys.executable, "-c", "import sys; from corhda_launch.composed import main; "
                       "sys.exit(main(sys.argv[1:2]))", str(spec_path), "--ros-args", *self.clock_remap()]
            self._spawn("composed", cmd, env)
            return
        for n in self.nodes:
            try:
                self._start_node(n, env)
            except PackageLookupError as exc:
                self.stop()
                raise GraphError(f"node {n.name}: {exc}") from exc

    def _start_node(self, n: NodeSpec, env: dict[str, str]) -> None:
        exe = resolve_executable(n.package, n.executable)
        if managed(n):
            n = replace(n, parameters={**n.parameters, "autostart": False})   # we drive its lifecycle
        cmd = [*n.prefix, str(exe), "--ros-args", "-r", f"__node:={n.name}",
               "-r", f"__ns:={rc.node_namespace(self.namespace)}",
               *self.clock_remap(), "--params-file", str(_params_file(n, self.log_dir))]
        self._spawn(n.name, cmd, {**env, **n.env}, n.niceness)

    def clock_remap(self) -> list[str]:
        """The remap rule putting this graph's /clock under its namespace (ros_contract.clock_topic):
        ``["-r", "/clock:=/robot_a/clock"]``; none in the default namespace and the root."""
        topic = rc.clock_topic(self.namespace)
        return [] if topic == rc.CLOCK.topic else ["-r", f"{rc.CLOCK.topic}:={topic}"]

    @staticmethod
    def _class_of(n: NodeSpec) -> str:
        """The composable class of the node's executable (the graph table's ``composable``)."""
        entry = table_entry(n.package, n.executable)
        if entry is None or not entry.composable:
            raise GraphError(f"node {n.name}: {n.package}/{n.executable} cannot be composed (no composable class "
                             f"in the graph table, {GRAPH_TABLE})")
        return entry.composable

    def _spawn(self, name: str, cmd: list[str], env: dict[str, str], niceness: int = 0) -> None:
        # own process group (the launcher signals each group), and SIGTERM from the kernel if the
        # launcher itself dies (even by SIGKILL): no node outlives the tool that started it
        def preexec() -> None:
            die_with_parent()
            if niceness:
                os.nice(niceness)

        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                start_new_session=True, bufsize=1, preexec_fn=preexec)
        self.children.append(_Child(name, proc, self.log_dir / f"{name}.log", self.echo))

    def spawn_aux(self, name: str, cmd: list[str]) -> _Child:
        """An auxiliary process of the graph (e.g. the recorder) on the graph's domain, supervised and
        stopped like the nodes. Started before the nodes, it is stopped after them."""
        if any(c.name == name for c in self.children):
            raise GraphError(f"a process named {name!r} runs already")
        self._spawn(name, cmd, self.env())
        self._aux.add(name)
        return self.children[-1]

    def child(self, name: str) -> _Child | None:
        return next((c for c in self.children if c.name == name), None)

    def kill(self, name: str, sig: int = signal.SIGKILL) -> int:
        """Signal one node's process group and wait for it (fault-injection and tests); its exit code."""
        c = self.child(name)
        if c is None:
            raise GraphError(f"no process named {name!r}")
        try:
            os.killpg(c.proc.pid, sig)
        except ProcessLookupError:
            pass
        code = c.proc.wait(timeout=30)
        c.join()
        self.exit_codes[name] = code
        return code

    def respawn(self, name: str) -> None:
        """Start an exited node again, as it was started (managed nodes come back configured and active)."""
        from corhda_launch.lifecycle import change_state

        spec = next((n for n in self.nodes if n.name == name), None)
        old = self.child(name)
        if spec is None or old is None or old.proc.poll() is None:
            raise GraphError(f"{name!r} is not an exited node of this graph")
        self.children.remove(old)
        self.exit_codes.pop(name, None)
        self._start_node(spec, self.env())
        if name in self.managed_nodes():
            def run(probe, ex) -> None:
                wait_until(lambda: (name, rc.node_namespace(self.namespace)) in
                           set(probe.get_node_names_and_namespaces()), 60.0, lambda: ex.spin_once(timeout_sec=0.05))
                change_state(probe, ex, self.qualified(name), "configure")
                change_state(probe, ex, self.qualified(name), "activate")
            self._with_probe(run, fresh=True)

    # -- readiness -----------------------------------------------------------------------
    def qualified(self, name: str) -> str:
        """Absolute name of a node, topic or service ``name`` of this graph (/corhda/hw_sim)."""
        return rc.resolve(name, self.namespace)

    def managed_nodes(self) -> list[str]:
        """Managed nodes the launcher drives (separate processes; composed nodes start themselves)."""
        if self.composed:
            return []
        return [n.name for n in self.nodes if managed(n)]

    def _with_probe(self, fn, fresh: bool = False):
        """``fn(node, executor)`` on the launcher's participant (opened on first use, closed by stop());
        ``fresh``: on a participant of its own, closed after (a respawned node: the kept participant still
        sees the exited process's node and services until their lease ends, and asked it, not the new one)."""
        if fresh:
            ctx, probe, ex = self._open_probe()
            try:
                return fn(probe, ex)
            finally:
                self._shutdown_probe(ctx, probe, ex)
        with self._probe_lock:
            if self._probe is None:
                self._probe = self._open_probe()
            _ctx, probe, ex = self._probe
            return fn(probe, ex)

    def _open_probe(self) -> tuple[Any, Any, Any]:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        ctx = Context()
        rclpy.init(context=ctx, domain_id=self.domain_id)
        try:
            # it lives as long as the graph but spins only during its own calls: no services of its
            # own, which a `ros2 param` or type-description query would wait on in vain
            probe = rclpy.create_node("_corhda_launcher_probe", context=ctx, enable_rosout=False,
                                      start_parameter_services=False, parameter_overrides=[
                                          Parameter("start_type_description_service", Parameter.Type.BOOL, False)])
            ex = SingleThreadedExecutor(context=ctx)
            ex.add_node(probe)
        except BaseException:
            rclpy.shutdown(context=ctx)
            raise
        return ctx, probe, ex

    def _close_probe(self) -> None:
        with self._probe_lock:
            if self._probe is not None:
                probe, self._probe = self._probe, None
                self._shutdown_probe(*probe)

    @staticmethod
    def _shutdown_probe(ctx, probe, ex) -> None:
        import rclpy

        try:
            ex.remove_node(probe)
            probe.destroy_node()
        finally:
            rclpy.shutdown(context=ctx)

    def wait_ready(self, timeout_s: float = 60.0, before_activate=None) -> None:
        """Block until every node is in the graph, the managed ones are configured and active (in
        scenario order: the drive side first), and the wait_for topics are matched.

        The managed nodes are activated only once the wait_for topics are matched and
        ``before_activate()`` (optional; e.g. the demo's recorder has matched) returned: discovery
        of the endpoints configure created is then over before the 1 kHz cycle starts (Fast DDS
        held the controller's publish() for hundreds of ms while matching, measured)."""
        from corhda_launch.lifecycle import LifecycleError, change_state

        def run(probe, ex) -> None:
            deadline = time.monotonic() + timeout_s

            def check_alive() -> None:
                dead = self.poll()
                if dead:
                    raise GraphError(f"node {dead[0]} exited with code {dead[1]} before it was ready:\n"
                                     + self.tail(dead[0]))
                if time.monotonic() > deadline:
                    raise GraphError(f"graph not ready after {timeout_s:.0f} s")

            while True:
                check_alive()
                names = set(probe.get_node_names_and_namespaces())
                if all((n.name, rc.node_namespace(self.namespace)) in names for n in self.nodes):
                    break
                ex.spin_once(timeout_sec=0.05)
            def wait_matched() -> None:
                pending = {n.name: n for n in self.nodes}
                while pending:
                    check_alive()
                    for name, spec in list(pending.items()):
                        topics = [self.qualified(t) for t in spec.wait_for]
                        if all(probe.count_publishers(t) > 0 and probe.count_subscribers(t) > 0 for t in topics):
                            del pending[name]
                    if pending:
                        ex.spin_once(timeout_sec=0.05)

            try:
                managed = self.managed_nodes()
                for name in managed:
                    change_state(probe, ex, self.qualified(name), "configure", max(1.0, deadline - time.monotonic()))
                wait_matched()
                if before_activate is not None:
                    before_activate(check_alive)
                for name in managed:
                    change_state(probe, ex, self.qualified(name), "activate", max(1.0, deadline - time.monotonic()))
            except LifecycleError as exc:
                check_alive()
                raise GraphError(str(exc)) from exc
            wait_matched()

        self._with_probe(run)

    def deactivate_managed(self, timeout_s: float = 5.0) -> None:
        """Deactivate the managed nodes in reverse order (the controller first: its controlled stop)."""
        from corhda_launch.lifecycle import LifecycleError, change_state, get_state

        def run(probe, ex) -> None:
            for name in reversed(self.managed_nodes()):
                c = self.child(name)
                if c is None or c.proc.poll() is not None:
                    continue
                try:
                    # only the transition valid in the node's state: an unconfigured or inactive node has
                    # nothing to deactivate (rclpy crashed on the invalid request before corhda_ros.lifecycle)
                    if get_state(probe, ex, self.qualified(name), timeout_s) != "active":
                        continue
                    change_state(probe, ex, self.qualified(name), "deactivate", timeout_s)
                except LifecycleError as exc:      # best effort: SIGINT follows anyway
                    say(f"[launch] {exc}")

        if self.managed_nodes():
            try:
                self._with_probe(run)
            except Exception as exc:  # noqa: BLE001 - never keep the graph alive because of this
                say(f"[launch] deactivating the managed nodes failed: {exc}")

    # -- supervision ---------------------------------------------------------------------
    def poll(self) -> tuple[str, int] | None:
        """(name, exit code) of the first required child that has exited, else None."""
        for c in self.children:
            code = c.proc.poll()
            if code is not None and c.name not in self.exit_codes:
                self.exit_codes[c.name] = code
                if self._required(c.name):
                    return c.name, code
        return None

    def _required(self, child_name: str) -> bool:
        if child_name == "composed" or child_name in self._aux:
            return True
        return next((n.required for n in self.nodes if n.name == child_name), True)

    def tail(self, name: str, lines: int = 20) -> str:
        for c in self.children:
            if c.name == name:
                c.join(0.5)
                return "".join(c.lines[-lines:])
        return ""

    def stop(self, timeout_s: float = 10.0) -> dict[str, int]:
        """Stop the nodes, then the auxiliary processes (the recorder sees the nodes' last messages):
        SIGINT to each process group, then SIGTERM / SIGKILL the stragglers; returns exit codes."""
        if self._stopping:
            return self.exit_codes
        self._stopping = True
        try:
            self.deactivate_managed()
        finally:
            self._close_probe()
        nodes = [c for c in self.children if c.name not in self._aux]
        aux = [c for c in self.children if c.name in self._aux]
        # one at a time, in reverse start order: the controller finishes its controlled stop while
        # the drive side it stops is still running
        for c in reversed(nodes):
            self._stop_group([c], timeout_s)
        # the recorder drains its queue and closes the bag: on a busy machine that takes a while,
        # and a killed recorder leaves a bag that needs reindexing
        self._stop_group(aux, max(timeout_s, 120.0))
        return self.exit_codes

    def _stop_group(self, children: list[_Child], timeout_s: float) -> None:
        for c in reversed(children):
            if c.proc.poll() is None:
                try:
                    os.killpg(c.proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + timeout_s
        for c in children:
            for sig in (None, signal.SIGTERM, signal.SIGKILL):
                if sig is not None and c.proc.poll() is None:
                    try:
                        os.killpg(c.proc.pid, sig)
                    except ProcessLookupError:
                        pass
                try:
                    c.proc.wait(timeout=max(0.5, deadline - time.monotonic()) if sig is None else 3.0)
                    break
                except subprocess.TimeoutExpired:
                    continue
            self.exit_codes.setdefault(c.name, c.proc.returncode)
            c.join()

    def __enter__(self) -> GraphLauncher:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _valid_namespace(ns: str) -> bool:
    import re

    return ns.strip("/") == "" or re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*", ns.strip("/")) \
        is not None


def run_scenario(scenario: Scenario, domain_id: int | None = None, duration_s: float | None = None,
                 composed: bool | None = None, ready_timeout_s: float = 60.0, namespace: str | None = None) -> int:
    """CLI helper: start, wait ready, supervise until duration/SIGINT/SIGTERM or a node dies."""
    try:
        launcher = GraphLauncher(scenario, domain_id=domain_id, composed=composed, namespace=namespace)
    except ScenarioError as exc:
        say(f"[launch] {exc}")
        return 2
    from corhda_ros.signal_flag import SignalFlag

    stop_flag = SignalFlag()
    old = {s: signal.signal(s, stop_flag.set) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    code = 0
    try:
        launcher.start()
        launcher.wait_ready(ready_timeout_s)
        say(f"[launch] {scenario.name}: {len(launcher.nodes)} nodes ready in {rc.node_namespace(launcher.namespace)} "
            f"on domain {launcher.domain_id} "
            f"({'composed' if launcher.composed else 'separate processes'}); logs in {launcher.log_dir}")
        t_end = time.monotonic() + duration_s if duration_s else None
        while not stop_flag.is_set():
            dead = launcher.poll()
            if dead:
                say(f"[launch] node {dead[0]} died with exit code {dead[1]}; stopping the graph")
                code = 1
                break
            if t_end is not None and time.monotonic() >= t_end:
                break
            time.sleep(0.1)
    except GraphError as exc:
        say(f"[launch] {exc}")
        code = 1
    finally:
        codes = launcher.stop()
        for s, h in old.items():
            signal.signal(s, h)
        say(f"[launch] stopped: {codes}")
    return code
