"""Where a sweep's cells run: the options and their command-line flags."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Optional

from lingp_mpc_ros.errors import ParameterError

#: Environment of every Dask worker process: one BLAS thread (our matrices are small and a second
#: thread only competes with the other workers for the cores).
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

#: Dask settings of the local cluster. Its background work costs CPU the cells need on a small
#: machine (measured with six flight cells on two workers: 29.5 s of CPU with Dask's defaults,
#: 24.0 s with these, the cells ~12 s in one process): no statistical profiler sampling every
#: running cell's stack at 100 Hz, no work stealing (one thread per worker, one cell at a time),
#: slower health and memory checks; and one cell per worker at a time (Dask's default sends a
#: second one ahead), so a queued cell waits at the scheduler, where a higher-priority cell that
#: becomes ready can still go first. No ``MALLOC_TRIM_THRESHOLD_=65536`` in the workers' environment
#: (Dask's default, which hands freed memory back to the OS at once and so fixes glibc's mmap
#: threshold: every numpy temporary over 128 kB is mapped and faulted in afresh): an MPC-FullGP
#: flight took 12x the page faults and 8.1 s of CPU instead of 6.7 with it in a plain process, and
#: 7.4 s in a worker against 6.5 s in the main process; without it 6.1 s in both (README, sweeps).
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.scheduler.work-stealing": False,
    "distributed.scheduler.worker-saturation": 1.0,
    "distributed.admin.tick.interval": "500ms",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
}


@dataclasses.dataclass(frozen=True)
class SweepOptions:
    """Where the cells run.

    Attributes
    ----------
    workers
        1: in this process, no Dask; N > 1: a LocalCluster of N processes, one thread each.
    scheduler
        Address of a running Dask scheduler (``tcp://host:8786``); overrides ``workers``.
    """

    workers: int = 1
    scheduler: Optional[str] = None

    def __post_init__(self) -> None:
        if int(self.workers) < 1:
            raise ParameterError(f"--workers {self.workers}: expected an integer >= 1")


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"--workers {text!r}: expected an integer >= 1")
    return value


def add_sweep_options(parser: argparse.ArgumentParser) -> None:
    """``--workers N`` and ``--scheduler ADDRESS`` on a subcommand (read them with :func:`sweep_options`)."""
    parser.add_argument("--workers", type=_workers, default=1, metavar="N",
                        help="cells at once: 1 (default) in this process; N > 1 a local Dask cluster of N processes")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run the cells on this running Dask scheduler (e.g. tcp://host:8786) instead")


def sweep_options(args: argparse.Namespace) -> SweepOptions:
    """The :class:`SweepOptions` of parsed :func:`add_sweep_options` flags."""
    return SweepOptions(args.workers, args.scheduler)
