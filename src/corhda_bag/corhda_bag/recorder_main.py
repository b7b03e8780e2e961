"""The demo's recorder as its own process: `python -m corhda_bag.recorder_main OUT [topics...]`.

Raw CDR subscriptions (no deserialisation) in a process of its own, so recording costs the 1 kHz
drive loop no GIL time; only the drive pair is 1 kHz, the other topics are batched (<= 100 Hz).
Prints one line `[recorder] matched` when every recorded topic has a publisher (the demo starts
the picks only then, so the bag sees the first one) and `[recorder] summary {json}` at the end.
Compression as rosbag2 offers it: `--compression-mode file --compression-format zstd`, or MCAP
chunk compression `--storage-preset-profile zstd_fast`.
SIGINT, SIGTERM and SIGHUP close the bag (metadata.yaml written), after taking what already reached
the recorder (`--drain`: the demo stops it after the nodes, and a recorder that fell behind on a busy
machine holds seconds of messages in its queues); a SIGKILLed recorder leaves an MCAP that
`corhda bag reindex` recovers.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys

from corhda_bag.bag import STORAGES, BagError, BagRecorder, add_compression_arguments, compression_from_args, record
from corhda_ros.signal_flag import SignalFlag


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m corhda_bag.recorder_main", description=__doc__.splitlines()[0])
    ap.add_argument("output", help="bag directory to create")
    ap.add_argument("topics", nargs="*", help="topics (default: the /corhda/ contract topics)")
    ap.add_argument("-s", "--storage", choices=STORAGES, default="mcap")
    ap.add_argument("--use-sim-time", action="store_true", help="receive timestamps from /clock")
    ap.add_argument("--matched-without", nargs="*", default=[], metavar="TOPIC",
                    help="announce `matched` without waiting for publishers of these topics (e.g. a replay "
                         "that starts after the announcement)")
    ap.add_argument("--drain", type=float, default=60.0, metavar="S",
                    help="after a stop signal, record what already reached the recorder until none came for "
                         "0.3 s, at most S seconds (default 60; 0: stop at once)")
    add_compression_arguments(ap)
    args = ap.parse_args(argv)
    if not 0.0 <= args.drain < 1e6:
        ap.error(f"--drain must be >= 0 seconds, got {args.drain}")
    stop = SignalFlag()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, stop.set)
    announced = [False]

    def progress(rec: BagRecorder) -> None:
        wanted = [t for t in rec.recorded_topics if t not in args.matched_without]
        if not announced[0] and wanted and rec.matched(wanted):
            announced[0] = True
            print("[recorder] matched", flush=True)

    try:
        summary = record(args.output, list(args.topics) or None, stop_event=stop, storage=args.storage,
                         use_sim_time=args.use_sim_time, on_progress=progress, progress_period_s=0.05,
                         compression=compression_from_args(args), drain_s=args.drain)
    except BagError as exc:
        print(f"[recorder] {exc}", file=sys.stderr, flush=True)
        return 1
    print("[recorder] summary " + json.dumps(summary.as_dict()), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
