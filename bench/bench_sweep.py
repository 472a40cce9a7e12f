"""Wall and CPU time of ``lingp table --quick`` with 1 and 2 workers, per process of the tree.

Runs the command in a child process, samples its process tree (psutil) every ``--sample-s``
and keeps each process's last user+sys CPU time, classified as the main process (client and,
for a LocalCluster, the scheduler and the nannies) and the Dask worker processes. The total CPU is the tree's
rusage once it has exited (every process reaped), so nothing sampled too late is lost.

    python bench/bench_sweep.py --workers 1 2 1 2 --out /tmp/bench_sweep

Per run it also reads the cells' ``timing.json``: their CPU summed (to compare a cell's cost in
one process with its cost in a worker) and the two lower bounds of a 2-worker wall time, the
longest chain of ``needs`` and half the cells' CPU.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil


def _role(proc: psutil.Process, root: int, parents: dict[int, int]) -> str:
    if proc.pid == root:
        return "main"
    depth, pid = 0, proc.pid
    while pid in parents and pid != root:
        pid, depth = parents[pid], depth + 1
    # A LocalCluster's scheduler and nannies are objects of the main process; each nanny spawns
    # one worker process (main -> worker); anything deeper is a worker's own child.
    return {1: "worker"}.get(depth, f"depth{depth}")


def run_once(workers: int, out: Path, sample_s: float, extra: list[str]) -> dict:
    cmd = [sys.executable, "-m", "lingp_mpc_ros.cli", "table", "--quick", "--workers", str(workers),
           "--out", str(out), *extra]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    load = os.getloadavg()
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    root = psutil.Process(proc.pid)
    cpu: dict[int, float] = {}
    roles: dict[int, str] = {}
    parents: dict[int, int] = {}
    while proc.poll() is None:
        try:
            procs = [root] + root.children(recursive=True)
        except psutil.NoSuchProcess:
            break
        for p in procs:
            try:
                parents.setdefault(p.pid, p.ppid())
                t = p.cpu_times()
                cpu[p.pid] = t.user + t.system
                roles.setdefault(p.pid, _role(p, proc.pid, parents))
            except psutil.NoSuchProcess:
                pass
        time.sleep(sample_s)
    err = proc.stderr.read().decode()
    proc.wait()
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{cmd} failed ({proc.returncode}):\n{err[-3000:]}")
    by_role: dict[str, float] = {}
    for pid, c in cpu.items():
        by_role[roles[pid]] = by_role.get(roles[pid], 0.0) + c
    total = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"workers": workers, "wall_s": wall, "cpu_s": total, "cpu_sampled_s": by_role,
            "load_before": load, "load_after": os.getloadavg()}


def cell_summary(out: Path) -> dict:
    """From the cells' ``timing.json``: their CPU summed, per worker pid, and the two lower
    bounds of a 2-worker wall time: the longest chain of ``needs`` and half the CPU sum (s)."""
    from lingp_mpc_ros.experiments.table_cells import table_cells
    from lingp_mpc_ros.experiments.table_params import load_table_params
    from lingp_mpc_ros.sweep.cell import TIMING_FILE, cell_folder

    params = load_table_params().for_quick()
    cells = table_cells(params, params.preset)
    timing = {c.key: json.loads((cell_folder(out, c.key) / TIMING_FILE).read_text()) for c in cells}
    chain: dict[str, float] = {}
    for c in cells:  # dependency order
        chain[c.key] = timing[c.key]["cpu_s"] + max((chain[k] for k in c.needs), default=0.0)
    per_pid: dict[int, float] = {}
    for t in timing.values():
        per_pid[t["pid"]] = per_pid.get(t["pid"], 0.0) + t["process_cpu_s"]
    cpu = sum(t["cpu_s"] for t in timing.values())
    return {"cells_cpu_s": cpu, "cells_process_cpu_s": per_pid, "chain_cpu_s": max(chain.values()),
            "half_cells_cpu_s": cpu / 2, "longest": sorted(((round(t["cpu_s"], 2), k) for k, t in timing.items()))[-4:]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2],
                        help="worker counts, run in this order; each (1, 2) pair is compared (default: one pair)")
    parser.add_argument("--out", type=Path, default=None, help="parent of the runs' output folders (default: a new temporary one)")
    parser.add_argument("--sample-s", type=float, default=0.5)
    parser.add_argument("extra", nargs="*", help="more lingp table arguments (after --)")
    args = parser.parse_args(argv)
    if args.out is None:
        args.out = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    rows = []
    for i, n in enumerate(args.workers):
        out = args.out / f"run{i}_w{n}"
        if out.exists():
            raise SystemExit(f"--out {out} exists: expected a fresh folder (a re-run would reuse its cells)")
        row = run_once(n, out, args.sample_s, args.extra)
        row.update(cell_summary(out))
        rows.append(row)
        print(json.dumps(row), flush=True)
    for a, b in zip(rows[::2], rows[1::2]):  # back-to-back pairs
        one, two = sorted((a, b), key=lambda r: r["workers"])
        print(f"pair: {one['workers']} worker(s) {one['wall_s']:.1f} s wall / {one['cpu_s']:.1f} s CPU, "
              f"{two['workers']} workers {two['wall_s']:.1f} s / {two['cpu_s']:.1f} s: {one['wall_s'] / two['wall_s']:.2f}x; "
              f"cells' CPU {one['cells_cpu_s']:.1f} / {two['cells_cpu_s']:.1f} s; 2-worker bound "
              f"max(chain {two['chain_cpu_s']:.1f}, half {two['half_cells_cpu_s']:.1f}) s; "
              f"load {one['load_before'][0]:.1f}-{two['load_after'][0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
