"""The in-process closed loop: tracking, constraints, the LinGP's gain, and the logs it writes."""

from __future__ import annotations

import json

import numpy as np

from lingp_mpc_ros.control import load_mpc_params
from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.experiments.plans import swap_plan
from lingp_mpc_ros.experiments.runner import run_flight
from lingp_mpc_ros.planning import load_planner_params

NO_DOWNWASH = {"effects": {"downwash": {"enabled": False}}}
JSON_KEYS = {"rms_z_error_m", "max_abs_z_error_m", "mean_pos_error_m", "step_time_median_s", "step_time_p95_s",
             "solver_failures", "min_separation_m"}


def _swap(dz_m: float):
    fly = load_fly_params()
    return swap_plan(load_planner_params(), dz_m, fly.lower_drone, fly.upper_drone)


def test_swap_without_downwash_tracks_within_bounds():
    m = run_flight(_swap(0.3), "linmpc", "realistic", 0, sim_extra_overrides=NO_DOWNWASH).metrics
    # Bounds: 2 mm RMS / 5 mm max in z for the lower drone, 5 mm mean 3-D error (measured ~0.1 mm / 0.7 mm).
    assert m.rms_z_error_m < 0.002 and m.max_abs_z_error_m < 0.005, m
    assert m.mean_pos_error_m < 0.005, m
    assert m.solver_failures == 0 and m.lqr_fallbacks == 0


def test_constraints_hold_on_the_executed_close_pass():
    # dz = 0.05 m is below the minimum separation: the collision half-spaces must push the drones apart.
    params = load_mpc_params()
    result = run_flight(_swap(0.05), "linmpc", "realistic", 0, sim_extra_overrides=NO_DOWNWASH, mpc_params=params)
    m, log = result.metrics, result.log
    lo, hi = params.model.input_bounds_radps2
    assert np.all(log.command_sq >= lo) and np.all(log.command_sq <= hi)
    assert m.max_tilt_rad <= params.constraints.tilt_max_rad
    # The half-spaces act on the linear prediction; 2 mm (2 % of r_min) covers the model mismatch.
    assert m.min_separation_m >= params.constraints.min_separation_m - 0.002, m
    assert m.lqr_fallbacks == 0


def test_lingp_reduces_rms_z_error_by_30_percent_on_realistic(swaps):
    nominal = json.loads(swaps["linmpc"][0])
    lingp = json.loads(swaps["linmpc_lingp"][0])
    assert lingp["rms_z_error_m"] <= 0.7 * nominal["rms_z_error_m"], (nominal, lingp)
    params = load_mpc_params()
    for run in (nominal, lingp):
        assert run["min_separation_m"] >= params.constraints.min_separation_m
        assert run["max_tilt_rad"] <= params.constraints.tilt_max_rad
        assert run["max_command_sq"] <= params.model.input_bounds_radps2[1]


def test_fly_json_is_one_object_with_the_metric_keys(swaps):
    for text, _ in swaps.values():
        lines = [line for line in text.splitlines() if line.strip()]
        assert len(lines) == 1
        obj = json.loads(lines[0])
        assert JSON_KEYS <= set(obj)


def test_fly_log_has_the_graph_topics_and_types_and_rosbags_reads_it(swaps):
    from rosbags.highlevel import AnyReader

    expected = {"/clock": "rosgraph_msgs/msg/Clock", "/gp/model": "lingp_mpc_msgs/msg/GPForceModel"}
    for d in ("cf1", "cf2"):
        expected.update({f"/{d}/pose": "geometry_msgs/msg/PoseStamped", f"/{d}/odom": "nav_msgs/msg/Odometry",
                         f"/{d}/cmd_motors": "lingp_mpc_msgs/msg/MotorCommand",
                         f"/{d}/reference": "lingp_mpc_msgs/msg/TrajectoryReference",
                         f"/{d}/lingp": "lingp_mpc_msgs/msg/LinearizedGP",
                         f"/{d}/status": "lingp_mpc_msgs/msg/ControllerStatus"})
    bag = swaps["linmpc_lingp"][1] / "fly.mcap"
    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == expected
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    # 8 s at 100 Hz control and 10 Hz linearization.
    assert counts["/cf1/cmd_motors"] == 800 and counts["/cf1/lingp"] == 80


def test_collect_writes_a_bag_that_gp_fit_fits_from(collected):
    root, model_path, out = collected
    assert (root / "collect.mcap").is_file() and model_path.is_file()
    fit = json.loads([line for line in out.splitlines() if '"nll"' in line][0])
    assert fit["success"] and fit["samples"] > 1000
