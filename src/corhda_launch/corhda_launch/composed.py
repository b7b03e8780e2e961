"""Run several CORHDA nodes composed in one process on one low-overhead executor.

Usage: python -m corhda_launch.composed SPEC.json, where SPEC is a list of
{"name", "class": "module:Class", "parameters": {...}, "namespace": "/corhda"} (written by the
launcher). Each class takes Node keyword arguments (node_name, namespace, parameter_overrides).
"""

from __future__ import annotations

import importlib
import json
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter

from corhda_ros.ros_qos import (
    autostart,
    freeze_heap,
    make_executor,
    single_threaded_blas,
    spin,
    spin_loop_of,
)


def instantiate(entry: dict):
    module, cls_name = entry["class"].split(":")
    cls = getattr(importlib.import_module(module), cls_name)
    overrides = [Parameter(k, value=v) for k, v in entry.get("parameters", {}).items()]
    return cls(node_name=entry["name"], namespace=entry.get("namespace", "/"), parameter_overrides=overrides)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m corhda_launch.composed SPEC.json", file=sys.stderr)
        return 2
    with open(args[0]) as fh:
        spec = json.load(fh)
    rclpy.init()
    nodes = []
    try:
        ex = make_executor()
        for entry in spec:
            node = instantiate(entry)
            nodes.append(node)
            if not autostart(node):
                return 2
            ex.add_node(node)
        single_threaded_blas()
        freeze_heap()
        print(f"composed: {', '.join(n.get_name() for n in nodes)}", flush=True)
        spin(ex, spin_loop_of(nodes))
        for n in nodes:
            if callable(getattr(n, "finish", None)):
                n.finish(ex)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for n in nodes:
            if callable(getattr(n, "summary", None)):
                print(n.summary(), flush=True)
            n.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
