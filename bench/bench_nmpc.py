"""Step time per controller in one run: LinMPC-LinGP (ADMM), MPC-LinGP and MPC-FullGP (SQP).

Scenario (as bench/bench_control.py): the lower drone of the paper's swap flown in closed loop
on the controller's own nonlinear model (RK4) with a synthetic downwash; the upper drone
follows its reference (also the neighbour prediction). A GP is fitted once to noisy samples of
the synthetic force; LinGP (D, c) is re-linearized from it every 10 steps (10 Hz). Each
controller flies the same scenario; wall-clock per ``step`` call, first 20 steps skipped.
``LinMPC-LinGP (c)`` is the exported C step (``lingp fly --backend c``), built with the host's
``cc`` (skipped with a line when there is none); the ratio line is printed against both rows.

Usage:  .venv/bin/python bench/bench_nmpc.py [--steps 600] [--rti]
"""

from __future__ import annotations

import argparse
import dataclasses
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


def run(name: str, make, steps: int, gp) -> dict:
    params = load_mpc_params()
    planner = load_planner_params()
    dt, n = params.control_period_s, params.horizon
    plan = plan_swap(planner.swap)
    ctrl = make(params, gp)
    fast = gp.fast_predictor()
    x = np.zeros(12)
    x[0:3] = plan.lower_start_m
    times, failures, err = [], 0, []
    lingp = None
    for i in range(steps):
        t = i * dt
        ref = plan.lower.horizon(t, n, dt)
        nb = plan.upper.horizon(t, n, dt)[:, 0:3]
        if i % 10 == 0:
            lin = linearize(gp, nb[0] - x[0:3], fast)
            lingp = (lin.D, lin.c_n)
        t0 = time.perf_counter()
        res = ctrl.step(t, x, ref, nb, lingp)
        times.append(time.perf_counter() - t0)
        failures += not res.success
        x = rk4_step(x, res.u_sq, params.model, dt, force_world_n=synthetic_downwash_n(nb[0] - x[0:3]))
        err.append(np.linalg.norm(x[0:3] - ref[0, 0:3]))
    st = np.array(times[20:])
    return {"name": name, "median_s": float(np.median(st)), "p95_s": float(np.percentile(st, 95)),
            "failures": failures, "rms_err_m": float(np.sqrt(np.mean(np.square(err))))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--rti", action="store_true", help="NMPC in real-time-iteration mode (1 SQP iteration per step)")
    args = ap.parse_args()
    nmpc = load_nmpc_params()
    if args.rti:
        nmpc = dataclasses.replace(nmpc, sqp=dataclasses.replace(nmpc.sqp, real_time_iteration=True, max_iterations=1))
    gp = fitted_gp()
    rows = [
        run("LinMPC-LinGP (admm)", lambda p, g: LinMpcController(p, backend="admm"), args.steps, gp),
        run("MPC-LinGP (sqp)", lambda p, g: NonlinearMpcController(p, nmpc, variant="lingp"), args.steps, gp),
        run("MPC-FullGP (sqp)", lambda p, g: NonlinearMpcController(p, nmpc, variant="fullgp", force_model=g), args.steps, gp),
    ]
    if shutil.which("cc"):
        rows.append(run("LinMPC-LinGP (c)", lambda p, g: CLinMpcController(p), args.steps, gp))
    else:
        print("no cc on PATH: the LinMPC-LinGP (c) row (exported C step) is skipped")
    print(f"{'controller':24s} {'median ms':>10s} {'p95 ms':>8s} {'failures':>9s} {'rms err mm':>11s}")
    for r in rows:
        print(f"{r['name']:24s} {1e3 * r['median_s']:10.3f} {1e3 * r['p95_s']:8.3f} {r['failures']:9d} {1e3 * r['rms_err_m']:11.2f}")
    ratio = rows[2]["median_s"] / rows[0]["median_s"]
    print(f"median step time MPC-FullGP / LinMPC-LinGP = {ratio:.1f}x (issue target >= 100x)")
    if len(rows) > 3:
        print(f"median step time MPC-FullGP / LinMPC-LinGP (c) = {rows[2]['median_s'] / rows[3]['median_s']:.1f}x")


if __name__ == "__main__":
    main()
