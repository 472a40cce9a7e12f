"""Step time per controller in one run: LinMPC-LinGP (ADMM), MPC-LinGP and MPC-FullGP (SQP).

Scenario (as bench/bench_control.py): the lower drone of the paper's swap flown in closed loop
on the controller's own nonlinear model (RK4) with a synthetic downwash; the upper drone
follows its reference (also the neighbour prediction). A GP is fitted once to noisy samples of
the synthetic force; LinGP (D, c) is re-linearized from it every 10 steps (10 Hz). Each
controller flies its own copy of the scenario, the flights interleaved in turns of ``--block``
steps (the order rotating every turn), so that a change of the machine's load hits every
controller alike while each keeps its caches within a turn; per ``step`` call the wall clock
and the process's CPU time are taken, the first 20 steps and each turn's first step skipped.
CPU time is the robust figure on a loaded machine: a step of several ms is preempted, which its
wall time counts and its CPU time does not.
``LinMPC-LinGP (c)`` is the exported C step (``lingp fly --backend c``), built with the host's
``cc`` (skipped with a line when there is none); the ratio lines are printed against both rows.
With ``--repeats R`` the interleaved run is repeated R times with new controllers: the table
pools every repeat's steps, the CPU-time ratio lines give the median ratio over the repeats
and its range.

Usage:  .venv/bin/python bench/bench_nmpc.py [--steps 600] [--repeats 3] [--block 50] [--rti]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import time
import warnings

import numpy as np

from lingp_mpc_ros.control import LinMpcController, load_mpc_params
from lingp_mpc_ros.control.nmpc import NonlinearMpcController
from lingp_mpc_ros.control.nmpc_params import load_nmpc_params
from lingp_mpc_ros.gp import GPConfig, fit_gp, linearize
from lingp_mpc_ros.model import rk4_step
from lingp_mpc_ros.onchip.host import CLinMpcController
from lingp_mpc_ros.planning import load_planner_params, plan_swap

warnings.simplefilter("ignore")


def synthetic_downwash_n(d: np.ndarray) -> np.ndarray:
    """Interaction force on the lower drone (N), d = p_upper - p_lower."""
    lateral = d[0] ** 2 + d[1] ** 2
    above = 1.0 / (1.0 + np.exp(-40.0 * d[2]))
    return np.array([0.0, 0.0, -0.06 * np.exp(-lateral / (2 * 0.06**2)) * above])


def fitted_gp(seed: int = 0):
    rng = np.random.default_rng(seed)
    x = rng.uniform([-0.6, -0.2, 0.1], [0.6, 0.2, 0.5], (600, 3))
    y = np.array([synthetic_downwash_n(d)[2] for d in x]) + rng.normal(0, 2e-3, 600)
    return fit_gp(x, y, GPConfig(restarts=0)).model


#: Steps skipped at the start of every flight (cold caches, first SQP from a cold guess).
WARMUP_STEPS = 20


def run_interleaved(makers: dict, steps: int, gp, block: int) -> dict[str, dict]:
    """Fly every controller of ``makers`` (name -> make(params, gp)) through the scenario, in
    turns of ``block`` steps each (the order rotating every turn); per controller the wall and CPU
    times (s) per step after the warm-up and without each turn's first step (its caches were
    the previous controller's), failures and the RMS position error (m)."""
    params = load_mpc_params()
    planner = load_planner_params()
    dt, n = params.control_period_s, params.horizon
    plan = plan_swap(planner.swap)
    fast = gp.fast_predictor()
    names = list(makers)
    ctrls = {name: make(params, gp) for name, make in makers.items()}
    x0 = np.zeros(12)
    x0[0:3] = plan.lower_start_m
    state = {name: x0.copy() for name in names}
    lingp: dict = {}
    rec = {name: {"wall_s": [], "cpu_s": [], "failures": 0, "err": []} for name in names}
    for turn, start in enumerate(range(0, steps, block)):
        for j in range(len(names)):
            name = names[(turn + j) % len(names)]
            x, r, ctrl = state[name], rec[name], ctrls[name]
            for i in range(start, min(start + block, steps)):
                t = i * dt
                ref = plan.lower.horizon(t, n, dt)
                nb = plan.upper.horizon(t, n, dt)[:, 0:3]
                if i % 10 == 0:
                    lin = linearize(gp, nb[0] - x[0:3], fast)
                    lingp[name] = (lin.D, lin.c_n)
                c0, w0 = time.process_time(), time.perf_counter()
                res = ctrl.step(t, x, ref, nb, lingp[name])
                w1, c1 = time.perf_counter(), time.process_time()
                if i >= WARMUP_STEPS and i > start:
                    r["wall_s"].append(w1 - w0)
                    r["cpu_s"].append(c1 - c0)
                r["failures"] += not res.success
                x = rk4_step(x, res.u_sq, params.model, dt, force_world_n=synthetic_downwash_n(nb[0] - x[0:3]))
                r["err"].append(np.linalg.norm(x[0:3] - ref[0, 0:3]))
            state[name] = x
    return rec


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--repeats", type=int, default=3, help="interleaved runs, each with new controllers")
    ap.add_argument("--block", type=int, default=50, help="steps per controller turn in an interleaved run")
    ap.add_argument("--rti", action="store_true", help="NMPC in real-time-iteration mode (1 SQP iteration per step)")
    args = ap.parse_args()
    nmpc = load_nmpc_params()
    if args.rti:
        nmpc = dataclasses.replace(nmpc, sqp=dataclasses.replace(nmpc.sqp, real_time_iteration=True, max_iterations=1))
    gp = fitted_gp()
    lin_py, lin_c, full = "LinMPC-LinGP (admm)", "LinMPC-LinGP (c)", "MPC-FullGP (sqp)"
    makers = {
        lin_py: lambda p, g: LinMpcController(p, backend="admm"),
        "MPC-LinGP (sqp)": lambda p, g: NonlinearMpcController(p, nmpc, variant="lingp"),
        full: lambda p, g: NonlinearMpcController(p, nmpc, variant="fullgp", force_model=g),
    }
    if shutil.which("cc"):
        makers[lin_c] = lambda p, g: CLinMpcController(p)
    else:
        print("no cc on PATH: the LinMPC-LinGP (c) row (exported C step) is skipped")
    load_before = os.getloadavg()
    cpu0, wall0 = time.process_time(), time.perf_counter()
    runs = [run_interleaved(makers, args.steps, gp, args.block) for _ in range(args.repeats)]
    cpu_total, wall_total = time.process_time() - cpu0, time.perf_counter() - wall0
    pooled = {name: {key: np.concatenate([run[name][key] for run in runs]) for key in ("wall_s", "cpu_s", "err")}
              for name in makers}
    print(f"{'controller':24s} {'median ms':>10s} {'p95 ms':>8s} {'failures':>9s} {'rms err mm':>11s} {'CPU med ms':>10s}")
    for name, r in pooled.items():
        failures = sum(run[name]["failures"] for run in runs)
        print(f"{name:24s} {1e3 * np.median(r['wall_s']):10.3f} {1e3 * np.percentile(r['wall_s'], 95):8.3f} {failures:9d} "
              f"{1e3 * np.sqrt(np.mean(np.square(r['err']))):11.2f} {1e3 * np.median(r['cpu_s']):10.3f}")
    med = {name: float(np.median(r["wall_s"])) for name, r in pooled.items()}
    print(f"median step time MPC-FullGP / LinMPC-LinGP = {med[full] / med[lin_py]:.1f}x (issue target >= 100x)")
    if lin_c in makers:
        print(f"median step time MPC-FullGP / LinMPC-LinGP (c) = {med[full] / med[lin_c]:.1f}x")
    for lin in (lin_py, lin_c) if lin_c in makers else (lin_py,):
        for key, what in (("cpu_s", "CPU time"), ("wall_s", "wall time")):
            ratios = [np.median(run[full][key]) / np.median(run[lin][key]) for run in runs]
            print(f"{what} per step MPC-FullGP / {lin}: {np.median(ratios):.1f}x, median of {len(ratios)} interleaved "
                  f"runs (min {min(ratios):.1f}, max {max(ratios):.1f})")
    print(f"load average before/after {load_before[0]:.2f}/{os.getloadavg()[0]:.2f}; "
          f"{cpu_total:.1f} s CPU in {wall_total:.1f} s wall")


if __name__ == "__main__":
    main()
