"""Cross-flight validation on real data: fit on one flight, measure the shrinkage on another.

What is carried over is :func:`~lingp_mpc_ros.gap.transfer.transferable`: the terms the source flight determines.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from lingp_mpc_ros.flightdata import load_flight
from lingp_mpc_ros.gap.config import GapParams
from lingp_mpc_ros.gap.dataset import GRAM_N, GapData, build_gap_data
from lingp_mpc_ros.gap.diagnose import diagnose, predict_effects
from lingp_mpc_ros.gap.transfer import transferable

PAIRS = (
    ("nanobench/B2_circle_fast_rep1.csv", "nanobench/B3_figure8_slow_rep1.csv"),
    ("nanobench/B3_figure8_slow_rep1.csv", "nanobench/B2_circle_fast_rep1.csv"),
    ("imrclab/flights/brushed_jana00_figure8_h0.7.csv", "imrclab/flights/brushed_jana02_figure8_h0.3.csv"),
    ("imrclab/flights/brushed_jana02_figure8_h0.3.csv", "imrclab/flights/brushed_jana00_figure8_h0.7.csv"),
    ("neural-swarm/dc20_random_walk_small_ground_01_cf50.csv", "neural-swarm/dc20_takeoff_landing_small_00_cf50.csv"),
)


def cross_flight_validation(real_dir: Path, params: Optional[GapParams] = None) -> list[dict]:
    """For each (fit, eval) pair of real logs: effects selected on the first, residual RMS (g) before/after on the second."""
    params = params or GapParams()
    out = []
    for fit_on, eval_on in PAIRS:
        a, b = real_dir / fit_on, real_dir / eval_on
        if not (a.exists() and b.exists()):
            continue
        flights = load_flight(a)
        source = build_gap_data(flights, params)
        diag = diagnose(flights, params, data=source)
        out.append({"fit_on": fit_on, "eval_on": eval_on, "effects": [f.name for f in diag.fitted],
                    **carry_over(diag.fitted, source, build_gap_data(load_flight(b), params), params)})
    return out


def carry_over(fitted, source: GapData, other: GapData, params: Optional[GapParams] = None) -> dict:
    """Residual force RMS (g, all rows of ``other``) before and after the effects fitted on ``source`` carry over,
    and the carried-over effects' parameters."""
    carried = transferable(fitted, source, params)
    rms = lambda r: float((r ** 2).sum(axis=1).mean() ** 0.5) / GRAM_N  # noqa: E731
    return {"before_g": rms(other.residual_n), "after_g": rms(other.residual_n - predict_effects(carried, other)),
            "carried": {f.name: f.params() for f in carried}}
