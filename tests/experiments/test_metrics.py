"""compute_metrics on a hand-built log whose every metric is worked out by hand below."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lingp_mpc_ros.experiments.metrics import FlightLog, compute_metrics


def _log() -> FlightLog:
    t = np.arange(5) * 0.1  # t[3] = 0.30000000000000004: the window's inclusive edge must still take it
    ez = np.array([5.0, 0.03, -0.04, 0.0, 7.0])  # outside the window (k = 0, 4): huge, must not count
    ref = np.zeros((5, 2, 3))
    ref[:, 0, 2] = 1.0
    ref[:, 1, 2] = 1.0 + ez  # cf2's reference at cf1's height
    pos = ref.copy()
    pos[:, 0, 2] += ez  # cf1 (lower): error (0, 0, ez)
    pos[:, 1] += [0.3, 0.4, 0.0]  # cf2: error (0.3, 0.4, 0), |.| = 0.5, and 0.5 from cf1 ...
    pos[4, 1] = pos[4, 0] + [0.05, 0.12, 0.0]  # ... except at k = 4 (outside the window): 0.13
    rpy = np.zeros((5, 2, 3))
    rpy[2, 1, 1] = -0.21  # largest tilt: pitch of cf2
    rpy[3, 0, 2] = 3.0  # yaw is not tilt
    cmd = np.full((4, 2, 4), np.nan)  # cf2 flown by the PID: no motor commands
    cmd[:, 0] = 2.0e6
    cmd[1, 0, 2] = 5.0e6
    step_time = np.arange(1, 9, dtype=float).reshape(4, 2) * 1e-3
    flags = np.zeros((4, 2), dtype=bool)
    failed, lqr, nominal = flags.copy(), flags.copy(), flags.copy()
    failed[0, 0] = failed[2, 0] = True
    lqr[2, 0] = True
    nominal[1, 0] = nominal[1, 1] = nominal[3, 0] = True
    return FlightLog(t, ("cf1", "cf2"), pos, ref, rpy, cmd, step_time, failed, lqr, nominal, flags.copy())


def test_metrics_of_a_hand_built_log():
    m = compute_metrics(_log(), "cf1", (0.1, 0.3), wall_time_s=0.2)
    assert m.rms_z_error_m == pytest.approx(math.sqrt((0.03 ** 2 + 0.04 ** 2 + 0.0) / 3), rel=1e-12)
    assert m.max_abs_z_error_m == pytest.approx(0.04, rel=1e-12)
    # Mean 3-D error over the window's 3 instants and both drones: (0.03 + 0.04 + 0 + 3 * 0.5) / 6.
    assert m.mean_pos_error_m == pytest.approx(1.57 / 6, rel=1e-12)
    # Step times 1..8 ms: median 4.5 ms; 95th percentile (linear) 7 + 0.65 ms.
    assert m.step_time_median_s == pytest.approx(4.5e-3, rel=1e-12)
    assert m.step_time_p95_s == pytest.approx(7.65e-3, rel=1e-12)
    assert (m.solver_failures, m.lqr_fallbacks, m.nominal_fallbacks, m.hold_steps) == (2, 1, 3, 0)
    assert m.min_separation_m == pytest.approx(0.13, rel=1e-12)  # whole flight, not only the window
    assert m.max_tilt_rad == pytest.approx(0.21, rel=1e-12)
    assert m.max_command_sq == 5.0e6  # the PID drone's NaN commands are ignored
    assert m.duration_s == pytest.approx(0.4, rel=1e-12)
    assert m.real_time_factor == pytest.approx(2.0, rel=1e-12)
    # Per drone: cf1 as above, cf2's z error is 0 (its error is lateral): cf1 is the worst.
    assert m.rms_z_error_by_drone_m == pytest.approx({"cf1": m.rms_z_error_m, "cf2": 0.0}, rel=1e-12)
    assert m.worst_rms_z_error_m == m.rms_z_error_m
    d = m.to_dict()
    assert set(d) >= {"rms_z_error_m", "min_separation_m", "real_time_factor", "worst_rms_z_error_m"}
    assert d["rms_z_error_by_drone_m"] == m.rms_z_error_by_drone_m


def test_metrics_of_the_upper_drone_and_a_pid_only_log():
    log = _log()
    upper = compute_metrics(log, "cf2", (0.1, 0.3), wall_time_s=0.0)
    assert upper.rms_z_error_m == 0.0 and upper.max_abs_z_error_m == 0.0  # cf2's z error is 0
    assert upper.worst_rms_z_error_m > 0.0  # ... but the worst drone is still cf1, whoever the tracked one is
    assert upper.real_time_factor == math.inf
    pid_only = FlightLog(**{**log.__dict__, "command_sq": np.full_like(log.command_sq, np.nan)})
    assert math.isnan(compute_metrics(pid_only, "cf1", (0.1, 0.3), 1.0).max_command_sq)
