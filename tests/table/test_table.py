"""lingp table: the --quick smoke run, the episode callable, the oracle row, the parameters."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lingp_mpc_ros.cli import main
from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.experiments.episodes import PassThroughEpisode, pass_through_plan
from lingp_mpc_ros.roles.fly_params import load_fly_params
from lingp_mpc_ros.experiments.table import ROWS
from lingp_mpc_ros.experiments.table_params import load_table_params, table_params_from_mapping
from lingp_mpc_ros.planning import load_planner_params

# The CI budget: 1 seed, 2 episodes, one column, dz 0.3 for the oracle check (the full --quick has
# all four; each column runs the same code: every row's swap at its dz). A second column cost
# 7 more flights, half of the fast loop's longest module.
QUICK_YAML = """
/table:
  ros__parameters:
    preset: realistic
    quick:
      n_seeds: 1
      n_episodes: 2
      dz_m: [0.3]
"""


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("table")
    params = root / "table.yaml"
    params.write_text(QUICK_YAML)
    out = root / "out"
    assert main(["table", "--quick", "--params", str(params), "--out", str(out)]) == 0
    return out


def test_quick_run_writes_every_row_and_column(quick_run):
    data = json.loads((quick_run / "table1.json").read_text())
    assert set(data["rows"]) == {spec.key for spec in ROWS}
    for key, row in data["rows"].items():
        assert set(row["columns"]) == {"0.3"}, key
        for cell in row["columns"].values():
            assert cell["n_seeds"] == 1 and np.isfinite(cell["mean"]) and cell["mean"] > 0
            assert cell["std"] == 0.0  # one seed
            assert cell["step_time_median_s"] > 0
        assert row["step_time_median_s"] > 0
    # Both strategies ran the same budget; the curve has the nominal point plus one per episode.
    for strategy in ("ucb", "random"):
        (run,) = data["bo_curve"][strategy]
        assert len(run["x_star_m"]) == 2 and len(run["eval_rms_z_error_m"]) == 3
    md = (quick_run / "table1.md").read_text()
    for spec in ROWS:
        assert spec.label in md
    for name in ("tracking.png", "bo_curve.png"):
        assert (quick_run / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_oracle_beats_nominal_on_realistic_at_dz_03(quick_run, swaps):
    rows = json.loads((quick_run / "table1.json").read_text())["rows"]
    # The oracle knows the true force of the last period; nominal LinMPC knows none. Measured
    # 2.0 mm against 10.8 mm (seed 0); asserted: at least 2x better.
    assert rows["oracle"]["columns"]["0.3"]["mean"] * 2.0 <= rows["linmpc"]["columns"]["0.3"]["mean"]
    # The nominal cell is the swap `lingp fly --controller linmpc` flies (same plan, preset, seed,
    # controllers): equal up to the JSON's rounding.
    fly = json.loads(swaps["linmpc"][0])
    assert rows["linmpc"]["columns"]["0.3"]["mean"] == pytest.approx(fly["rms_z_error_m"], rel=1e-9)


def test_episode_returns_the_lower_drones_samples_and_a_finite_cost():
    fly = load_fly_params()
    x_star = np.array([0.0, 0.0, 0.3])
    episode = PassThroughEpisode("realistic", 0)
    outcome = episode(x_star, None)
    assert np.isfinite(outcome.tracking_cost) and outcome.tracking_cost > 0
    # One sample per odometry tick of the 7 s flight, minus the derivative window's edges.
    assert outcome.force_z_n.size > 500 and outcome.force_inputs_m.shape == (outcome.force_z_n.size, 3)
    # Independent truth: the samples' d is the upper minus lower TRUE position within mocap noise + latency.
    log = episode.last_result.log
    i_low, i_up = log.names.index(fly.lower_drone), log.names.index(fly.upper_drone)
    d_true = log.position_m[:, i_up] - log.position_m[:, i_low]
    nearest = np.min(np.linalg.norm(outcome.force_inputs_m[:, None, :] - d_true[None, ::5, :], axis=2), axis=1)
    assert np.percentile(nearest, 95) < 0.02
    # While the pair holds at x* the lower drone is under the jet: f_z is clearly negative
    # (the realistic preset gives about -0.08 N at d = (0, 0, 0.3) m) and near the simulator's truth.
    plan = pass_through_plan(x_star, load_planner_params(), fly, episode.params)
    # Nominal LinMPC sags under the jet (~5 cm), so select on d_xy and a loose d_z band.
    d = outcome.force_inputs_m
    at_x = (np.linalg.norm(d[:, 0:2] - x_star[0:2], axis=1) < 0.01) & (np.abs(d[:, 2] - x_star[2]) < 0.1)
    assert at_x.sum() > 20
    truth = episode.last_result.interaction_force_n[:, i_low, 2]
    t_hold = (log.t_s[:-1] >= plan.metric_window_s[1] - 1.0) & (log.t_s[:-1] <= plan.metric_window_s[1])
    assert np.median(outcome.force_z_n[at_x]) < -0.03
    # Measured -0.0822 N against the truth's -0.0824 N (0.3 %); the samples scatter by 0.3 mN (std)
    # and the truth varies by 0.25 mN over the hold: 2 % of the force.
    truth_n = np.median(truth[t_hold])
    assert abs(np.median(outcome.force_z_n[at_x]) - truth_n) < 0.02 * abs(truth_n)
    # J (m^2) is the mean squared z error over the flight's metric window: the square of the
    # RMS z error that compute_metrics reports for the same window (to rounding).
    assert outcome.tracking_cost == pytest.approx(outcome.info["rms_z_error_m"] ** 2, rel=1e-9)


def test_table_params_reject_bad_values_by_name():
    assert load_table_params().dz_m == (0.5, 0.4, 0.3, 0.2)
    with pytest.raises(ParameterError, match="dz_m"):
        table_params_from_mapping({"dz_m": [0.3, -1]}, "test")
    with pytest.raises(ParameterError, match="preset"):
        table_params_from_mapping({"preset": "windy"}, "test")
    with pytest.raises(ParameterError, match="n_episodes"):
        table_params_from_mapping({"quick": {"n_episodes": 0}}, "test")
