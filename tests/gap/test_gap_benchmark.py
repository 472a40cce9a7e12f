"""Synthetic benchmark: simulator flights with a hidden effect; the diagnosis sees only the logs.

12 seeded cases of 40 s (8 single effects, 1 no-effect, 1 two-effect, 1 outside the library,
1 downwash of a shape outside the library's family). Truth is the simulator's switched-on effect,
never read by the diagnosis. Tolerances: the issue's >= 90 % on single-effect cases, no significant
gap on the no-effect case, "unexplained" on the outside case, both effects found in the two-effect
case, and the systematic residual at least halved where an effect was hidden.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from lingp_mpc_ros.gap.benchmark import other_shape_downwash_z_n, run_benchmark
from lingp_mpc_ros.gap.diagnose import NO_GAP, UNEXPLAINED
from lingp_mpc_ros.gap.effects import Downwash

# Effects the force channel cannot tell apart (the benchmark's docstring): a thrust factor and a mass
# offset give the same force; a pose latency and a motor lag the same first-order term.
SAME_FORCE = ({"thrust_scale", "mass_offset"}, {"motor_lag", "mocap_latency"})


def _found(effect, selected):
    return any(s == effect or any({s, effect} <= pair for pair in SAME_FORCE) for s in selected)


def _systematic_shrinkage(case, floor_g):
    """Share of the residual RMS above the noise floor (in quadrature) that the fitted effects remove."""
    before = math.sqrt(max(case["residual_rms_before_g"] ** 2 - floor_g ** 2, 0.0))
    after = math.sqrt(max(case["residual_rms_after_g"] ** 2 - floor_g ** 2, 0.0))
    return 1.0 - after / before


@pytest.fixture(scope="module")
def summary():
    return run_benchmark(n_cases=12, seed=0, duration_s=40.0)


def test_single_effects_identified(summary):
    single = summary["by_kind"]["single"]
    assert single["n"] == 8
    assert single["accuracy"] >= 0.9, summary["cases"]


def test_no_false_alarm_on_no_effect_case(summary):
    assert summary["no_effect_cases"] >= 1
    assert summary["false_alarms"] == 0
    assert all(c["verdict"] == NO_GAP for c in summary["cases"] if c["kind"] == "none")


def test_outside_library_reported_unexplained(summary):
    outside = [c for c in summary["cases"] if c["kind"] == "outside"]
    assert outside and all(c["verdict"] == UNEXPLAINED for c in outside)


def test_two_effects_both_found(summary):
    two = [c for c in summary["cases"] if c["kind"] == "two"]
    assert two
    for case in two:
        assert len(case["hidden"]) == 2
        assert all(_found(e, case["selected"]) for e in case["hidden"]), case


def test_other_shape_is_outside_the_library_family():
    """Premise of the shape case: the library's downwash, fitted (shape and gain) to the other shape on
    the benchmark's geometry (d_z 0.2-0.5 m, d_xy < 0.2 m), leaves a residual; its own family would
    leave none. Measured 8.0 % of the force's RMS; asserted >= 5 %."""
    dz, dxy = np.meshgrid(np.linspace(0.2, 0.5, 16), np.linspace(0.0, 0.2, 41))
    d = np.stack([dxy.ravel(), np.zeros(dxy.size), dz.ravel()], axis=1)[:, None, :]
    target = other_shape_downwash_z_n(d[:, 0], 0.155)
    lib = Downwash()

    def residual(shape):
        basis = lib.basis(_Rows(d), shape, {})[:, 2, 0]
        return basis * (basis @ target) / (basis @ basis) - target

    start = min(itertools.product(*lib.shape_grid), key=lambda th: float(np.sum(residual(th) ** 2)))
    lo, hi = zip(*lib.shape_bounds)
    fit = least_squares(residual, start, bounds=(lo, hi))
    assert np.sqrt(np.mean(fit.fun ** 2)) >= 0.05 * np.sqrt(np.mean(target ** 2))


class _Rows:
    """The one field the library's downwash basis reads."""

    def __init__(self, d):
        self.neighbour_d_m = d

    def __len__(self):
        return self.neighbour_d_m.shape[0]


def test_other_shape_downwash_and_shrinkage(summary):
    shape = [c for c in summary["cases"] if c["kind"] == "shape"]
    assert shape and shape[0]["top_effect"] == "downwash"
    assert summary["median_residual_shrinkage"] > 0.2
    # Noise floor: the no-effect case's residual RMS (0.64 g). Where an effect outside the single-effect
    # grid was hidden, the fitted effects remove at least half of what lies above it (measured: two
    # effects 84 %, other shape 78 %).
    floor = min(c["residual_rms_before_g"] for c in summary["cases"] if c["kind"] == "none")
    for case in summary["cases"]:
        if case["kind"] in ("two", "shape"):
            assert _systematic_shrinkage(case, floor) >= 0.5, case


@pytest.fixture(scope="module")
def swaps_and_hover():
    return run_benchmark(n_cases=0, seed=0, duration_s=20.0, n_swap=2, n_hover=1)


def test_swap_with_motor_lag_names_downwash_first_and_hover_only_logs_are_diagnosed(swaps_and_hover):
    """Swaps with slow motors (tau 0.05-0.10 s) and the realistic downwash both on: downwash first by
    consequence. Both drones hovering the whole flight in a steady
    wind: the wind is found (the logs have no take-off, no motion)."""
    cases = swaps_and_hover["cases"]
    assert [c["kind"] for c in cases] == ["swap", "swap", "hover"]
    for case in cases[:2]:
        assert case["hidden"] == ["downwash", "motor_lag"] and case["top_effect"] == "downwash", case
    assert cases[2]["top_effect"] == "bias_wind" and cases[2]["correct"], cases[2]
