"""`corhda bag record|play|info|reindex` (same handlers as `ros2 bag` of the fallback)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    from .bag import add_bag_verbs

    p = sub.add_parser("bag", help="record / play / inspect rosbag2 bags (mcap or sqlite3, raw CDR)")
    add_bag_verbs(p)
