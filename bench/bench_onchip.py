"""Benchmark the exported C step (host build, ctypes) against the Python step, ratio in one run.

Inputs: the package's recorded closed-loop steps (lingp_mpc_ros/onchip/data, the realistic swap
at dz 0.3 m, seed 0, LinGP and collision half-spaces active), replayed through three
controllers in the same loop, interleaved step by step so that machine load hits all alike:

- ``python``: LinMpcController.step (ADMM backend), the whole step;
- ``c_step``: CLinMpcController.step, the whole step (Python input checks + ctypes + C);
- ``c_core``: the C call lingp_mpc_step alone on inputs set beforehand (what runs on the chip).

Printed: median wall time per step and the ratios python / c_step and python / c_core.

Usage:  .venv/bin/python bench/bench_onchip.py [--horizons 20 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lingp_mpc_ros.control import LinMpcController, load_mpc_params
from lingp_mpc_ros.onchip.host import CLinMpcController, step_arrays
from lingp_mpc_ros.onchip.record import RecordedSteps
from lingp_mpc_ros.onchip.target import default_recording


def run(horizon: int, repeats: int) -> dict:
    params = load_mpc_params()
    steps = RecordedSteps.load(default_recording())
    py, c_full, c_core = (LinMpcController(params, "admm", horizon), CLinMpcController(params, horizon),
                          CLinMpcController(params, horizon))
    times = {"python": [], "c_step": [], "c_core": []}
    for _ in range(repeats):
        for ctrl in (py, c_full, c_core):
            ctrl.reset()
        for i in range(len(steps)):
            args = steps.step_args(i, horizon)
            t0 = time.perf_counter()
            py.step(0.0, *args)
            t1 = time.perf_counter()
            c_full.step(0.0, *args)
            t2 = time.perf_counter()
            x0, x_ref, u_ref, nb, d_mat, c_n = step_arrays(c_core.problem, *args)
            c_core.c_step.set_inputs(x_ref, u_ref, nb, d_mat, c_n)
            t3 = time.perf_counter()
            c_core.c_step.step(x0)
            t4 = time.perf_counter()
            times["python"].append(t1 - t0)
            times["c_step"].append(t2 - t1)
            times["c_core"].append(t4 - t3)
    med = {k: float(np.median(v)) for k, v in times.items()}
    return {"horizon": horizon, "steps": len(steps) * repeats, **{f"{k}_median_s": v for k, v in med.items()},
            "ratio_python_over_c_step": med["python"] / med["c_step"],
            "ratio_python_over_c_core": med["python"] / med["c_core"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizons", type=int, nargs="+", default=[20, 10])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    for n in args.horizons:
        r = run(n, args.repeats)
        print(f"N = {r['horizon']:>3} ({r['steps']} steps): python {r['python_median_s'] * 1e3:.3f} ms, "
              f"C step (ctypes) {r['c_step_median_s'] * 1e3:.3f} ms, C core {r['c_core_median_s'] * 1e6:.1f} us; "
              f"python / C step {r['ratio_python_over_c_step']:.1f}x, python / C core {r['ratio_python_over_c_core']:.1f}x")


if __name__ == "__main__":
    main()
