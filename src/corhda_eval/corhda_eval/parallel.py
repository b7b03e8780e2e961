"""Independent tasks over Dask distributed (a LocalCluster of worker processes by default, an existing
scheduler by address, or in this process), and the plant kernel compiled once before the workers start.
Used by the robustness sweep, the stop suite and self-calibration's population runs.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any


def warm_kernels() -> None:
    """Compile (and cache on disk) the numba plant kernel once, before any worker needs it."""
    from corhda_hw_sim.plant import Plant

    p = Plant("nominal")
    p.step(p.hold_command())


def map_tasks(fn: Callable[[Any], Any], tasks: Sequence[Any], workers: int = 2, scheduler: str | None = None,
              on_submit: Callable[[], None] | None = None) -> Iterator[Any]:
    """``fn`` over ``tasks`` on Dask (a LocalCluster of ``workers`` processes, or the scheduler at
    ``scheduler``), results as they complete; ``workers`` 0 without a scheduler runs them here, in order."""
    if workers == 0 and scheduler is None:
        for t in tasks:
            yield fn(t)
        return
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        import dask.distributed  # dask.config comes with it

        # one BLAS thread per worker: the workers are the parallelism (no oversubscription).
        # A plant ran 10-15 % slower in a default Dask worker than in a plain process
        # (measured): the nanny's MALLOC_TRIM_THRESHOLD_=65536 has glibc hand every freed
        # array back to the OS (page faults on the next one), and the worker's event loop
        # wakes often (statistical profiler every 10 ms, ticks, monitors), taking the GIL
        one = {v: "1" for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
        quiet = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                 "distributed.admin.system-monitor.interval": "10s",
                 "distributed.worker.memory.monitor-interval": "1s",
                 "distributed.nanny.pre-spawn-environ": dict(one)}
        with dask.config.set(quiet):
            cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=40, env=one)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = client.map(fn, list(tasks), pure=False)
        if on_submit is not None:
            on_submit()
        for fut in as_completed(futures):
            yield fut.result()
            del fut
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
