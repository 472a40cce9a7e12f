"""Benchmark one control step (state in -> command out, LinGP affine terms included).

Scenario: the lower drone of the paper's swap (dz from params/planner.yaml) flown in closed
loop on the controller's own nonlinear model (RK4) with a synthetic downwash force; the
upper drone follows its reference, which is also the neighbour prediction. A LinGP (D, c)
of that synthetic force is re-linearized every 10 steps (10 Hz). Timings are wall-clock per
call of LinMpcController.step, printed as median / p95 and as ratios against an LQR step
(u = u_hover (1 - K x), clamped) timed in the same run; the last two columns are the same
medians in the process's CPU time (robust to preemption on a loaded machine).

A second measurement: ADMM iterations needed to get as close to a tight reference solution
as OSQP's answer (default settings) is.

A third: the same step with K = 0..4 neighbours (N = 20): the upper drone of the swap plus
copies of its path offset by NEIGHBOUR_OFFSETS_M, each with its own synthetic downwash (summed
in the simulated force) and its own LinGP term and collision half-space in the MPC.

Rows: ``admm`` and ``osqp`` are the Python controller (LinMpcController) with each QP backend;
``c`` is the exported C step (``lingp fly --backend c``, CLinMpcController: the inputs'
shapes checked in Python, copied to float32, then the C calls), built with the host's ``cc``
(skipped with a line when there is none). Its "x LQR" is against the Python LQR step of the same run.

Usage:  .venv/bin/python bench/bench_control.py [--horizons 10 20 30] [--steps 800]
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import time
import warnings

import numpy as np

from lingp_mpc_ros.control import LinMpcController, load_mpc_params
from lingp_mpc_ros.model import rk4_step
from lingp_mpc_ros.onchip.host import CLinMpcController
from lingp_mpc_ros.planning import load_planner_params, plan_swap

warnings.simplefilter("ignore", PendingDeprecationWarning)


def synthetic_downwash_n(d: np.ndarray) -> np.ndarray:
    """A smooth stand-in for the interaction force on the lower drone (N), d = p_upper - p_lower."""
    lateral = d[0] ** 2 + d[1] ** 2
    above = 1.0 / (1.0 + np.exp(-40.0 * d[2]))
    return np.array([0.0, 0.0, -0.06 * np.exp(-lateral / (2 * 0.06**2)) * above])


#: Offsets (m) of the neighbours' paths from the swap's upper drone; the first K are flown.
NEIGHBOUR_OFFSETS_M = np.array([[0.0, 0.0, 0.0], [0.0, 0.2, 0.05], [0.0, -0.2, 0.1], [0.15, 0.0, 0.25]])


def linearize(d0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """LinGP-style D (3, 3), c (3,) of the synthetic force around d0 (central differences)."""
    h = 1e-5
    jac = np.stack([(synthetic_downwash_n(d0 + h * e) - synthetic_downwash_n(d0 - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
    return jac, synthetic_downwash_n(d0) - jac @ d0


def run(backend: str, horizon: int, steps: int, neighbours: int | None = None) -> dict:
    """Closed-loop step timings; ``neighbours`` = K flies the first K paths of NEIGHBOUR_OFFSETS_M
    (None: the upper drone only, passed as a single (N+1, 3) path as before K existed)."""
    params = dataclasses.replace(load_mpc_params(), horizon=horizon)
    planner = load_planner_params()
    dt = params.control_period_s
    plan = plan_swap(planner.swap)
    ctrl = CLinMpcController(params) if backend == "c" else LinMpcController(params, backend=backend)
    prob = ctrl.problem
    offsets = NEIGHBOUR_OFFSETS_M[: 1 if neighbours is None else neighbours]
    x = np.zeros(12)
    x[0:3] = plan.lower_start_m
    lingp = None
    step_times, lqr_times, step_cpu, lqr_cpu, iters, fallbacks, failures, min_sep = [], [], [], [], [], 0, 0, np.inf
    for i in range(steps):
        t = i * dt
        ref = plan.lower.horizon(t, horizon, dt)
        paths = plan.upper.horizon(t, horizon, dt)[None, :, 0:3] + offsets[:, None, :]
        nb = paths[0] if neighbours is None else (paths if len(offsets) else None)
        if i % 10 == 0 and len(offsets):
            terms = [linearize(path[0] - x[0:3]) for path in paths]
            lingp = terms[0] if neighbours is None else (np.stack([d for d, _ in terms]), sum(c for _, c in terms))
        c0, t0 = time.process_time(), time.perf_counter()
        res = ctrl.step(t, x, ref, nb, lingp)
        t1, c1 = time.perf_counter(), time.process_time()
        t_lqr = time.perf_counter()  # the LQR's wall window without the process_time call
        # Baseline in the same loop: the clamped LQR step on the same state.
        u_lqr = np.clip(-prob.lqr.k @ (x - np.concatenate([ref[0, 0:3], [0, 0, 0], ref[0, 3:6], [0, 0, 0]])), prob.u_lo, prob.u_hi)
        u_lqr_sq = prob.u_hover_sq * (1.0 + u_lqr)
        t2, c2 = time.perf_counter(), time.process_time()
        step_times.append(t1 - t0)
        lqr_times.append(t2 - t_lqr)
        step_cpu.append(c1 - c0)
        lqr_cpu.append(c2 - c1)
        iters.append(res.iterations)
        fallbacks += res.fallback_used
        failures += not res.success
        force = sum((synthetic_downwash_n(path[0] - x[0:3]) for path in paths), np.zeros(3))
        x = rk4_step(x, res.u_sq, params.model, dt, force_world_n=force)
        if len(offsets):
            min_sep = min(min_sep, float(np.min(np.linalg.norm(paths[:, 0] - x[0:3], axis=1))))
    del u_lqr_sq
    st, lq = np.array(step_times[20:]), np.array(lqr_times[20:])  # skip the first steps (cold caches)
    st_cpu, lq_cpu = np.array(step_cpu[20:]), np.array(lqr_cpu[20:])
    return {
        "backend": backend,
        "N": horizon,
        "K": len(offsets),
        "median_ms": 1e3 * np.median(st),
        "p95_ms": 1e3 * np.percentile(st, 95),
        "lqr_median_ms": 1e3 * np.median(lq),
        "ratio_median": np.median(st) / np.median(lq),
        "ratio_p95": np.percentile(st, 95) / np.median(lq),
        "iters_median": float(np.median(iters)),
        "iters_max": int(np.max(iters)),
        "not_converged": failures,
        "fallbacks": fallbacks,
        "min_sep_m": min_sep,
        "cpu_median_ms": 1e3 * np.median(st_cpu),
        "cpu_ratio_median": np.median(st_cpu) / np.median(lq_cpu),
    }


def admm_iterations_to_osqp_accuracy(horizon: int, steps: int, every: int = 20) -> list[int]:
    """Per sampled step: ADMM iterations (same warm start) until |U - U_ref| <= |U_osqp - U_ref|."""
    base = dataclasses.replace(load_mpc_params(), horizon=horizon)
    tight = dataclasses.replace(base, osqp=dataclasses.replace(base.osqp, eps_abs=1e-9, eps_rel=1e-9, max_iter=100000, polishing=False))
    planner = load_planner_params()
    dt = base.control_period_s
    plan = plan_swap(planner.swap)
    admm = LinMpcController(base, backend="admm")
    osqp_default = LinMpcController(base, backend="osqp")
    osqp_tight = LinMpcController(tight, backend="osqp")
    x = np.zeros(12)
    x[0:3] = plan.lower_start_m
    counts: list[int] = []
    lingp = None
    for i in range(steps):
        t = i * dt
        ref = plan.lower.horizon(t, horizon, dt)
        nb = plan.upper.horizon(t, horizon, dt)[:, 0:3]
        if i % 10 == 0:
            lingp = linearize(nb[0] - x[0:3])
        if i % every == 0:
            step = admm.build_step(x, ref, nb, lingp)
            u_ref = osqp_tight.backend.solve(step).u_n
            err_osqp = np.max(np.abs(osqp_default.backend.solve(step).u_n - u_ref))
            saved = (admm.backend._slack, admm.backend._dual)
            for k in range(1, 2001):
                admm.backend._slack, admm.backend._dual = saved
                if np.max(np.abs(admm.backend.solve(step, max_iter=k).u_n - u_ref)) <= err_osqp:
                    break
            admm.backend._slack, admm.backend._dual = saved
            counts.append(k)
        res = admm.step(t, x, ref, nb, lingp)
        x = rk4_step(x, res.u_sq, base.model, dt, force_world_n=synthetic_downwash_n(nb[0] - x[0:3]))
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizons", type=int, nargs="+", default=[10, 20, 30])
    parser.add_argument("--steps", type=int, default=800, help="control steps per run (swap lasts 8 s = 800)")
    args = parser.parse_args()
    backends = ("admm", "osqp", "c") if shutil.which("cc") else ("admm", "osqp")
    if "c" not in backends:
        print("no cc on PATH: the c rows (exported C step) are skipped")
    print(f"{'backend':7s} {'N':>3s} {'median ms':>10s} {'p95 ms':>8s} {'LQR ms':>8s} {'x LQR':>7s} {'it med':>6s} {'it max':>6s} {'unconv':>6s} {'fallbk':>6s} {'min sep m':>9s}"
          f" {'CPU ms':>7s} {'CPU x LQR':>9s}")
    for n in args.horizons:
        for backend in backends:
            r = run(backend, n, args.steps)
            print(
                f"{r['backend']:7s} {r['N']:3d} {r['median_ms']:10.3f} {r['p95_ms']:8.3f} {r['lqr_median_ms']:8.4f} "
                f"{r['ratio_median']:7.1f} {r['iters_median']:6.0f} {r['iters_max']:6d} {r['not_converged']:6d} {r['fallbacks']:6d} {r['min_sep_m']:9.3f}"
                f" {r['cpu_median_ms']:7.3f} {r['cpu_ratio_median']:9.1f}"
            )
    counts = admm_iterations_to_osqp_accuracy(20, args.steps)
    print(f"ADMM iterations to OSQP's accuracy (N=20, {len(counts)} sampled steps): median {np.median(counts):.0f}, max {max(counts)}")
    print("K neighbours (N=20; x LQR = median and p95 step over the median LQR step of the same run):")
    print(f"{'backend':7s} {'K':>3s} {'median ms':>10s} {'p95 ms':>8s} {'LQR ms':>8s} {'x LQR':>7s} {'p95 x':>7s} {'it med':>6s} {'it max':>6s} {'unconv':>6s} {'fallbk':>6s} {'min sep m':>9s}"
          f" {'CPU ms':>7s} {'CPU x LQR':>9s}")
    for k_nb in range(len(NEIGHBOUR_OFFSETS_M) + 1):
        for backend in backends:
            r = run(backend, 20, args.steps, neighbours=k_nb)
            print(
                f"{r['backend']:7s} {r['K']:3d} {r['median_ms']:10.3f} {r['p95_ms']:8.3f} {r['lqr_median_ms']:8.4f} "
                f"{r['ratio_median']:7.1f} {r['ratio_p95']:7.1f} {r['iters_median']:6.0f} {r['iters_max']:6d} {r['not_converged']:6d} "
                f"{r['fallbacks']:6d} {r['min_sep_m']:9.3f} {r['cpu_median_ms']:7.3f} {r['cpu_ratio_median']:9.1f}"
            )


if __name__ == "__main__":
    main()
