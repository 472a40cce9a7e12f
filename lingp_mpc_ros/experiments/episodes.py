"""The BO's episode and evaluation callables, flown in the in-process closed loop.

- :class:`PassThroughEpisode` is the ``episode(x_star_m, force_model) -> EpisodeOutcome`` of
  :func:`lingp_mpc_ros.bo.run_episodes`: the motion-planning oracle
  (:func:`~lingp_mpc_ros.planning.plan_pass_through`) plans both drones through x*, the
  current LinMPC-LinGP (nominal LinMPC while there is no force model) flies it, and the
  flight's own messages go through the force estimator's sample path
  (:class:`~lingp_mpc_ros.roles.force_estimator.ForceEstimatorCore`, the same code the
  ``gp_force_estimator`` node runs), so the GP only ever sees measured forces.
- :class:`SwapEvaluation` is ``evaluate(force_model) -> float``: the swap's RMS z error with
  that model (the curve of ``bo_curve.png``).

The episode's tracking cost J (m^2) is the MEAN SQUARED z error of the lower drone over the
interaction window [t_meet - lead_s, t_leave] (the approach's last ``lead_s`` and the hold at
x*), true positions at the control rate. The interaction samples are the lower drone's f_z
against d = p_upper - p_lower over the whole episode.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from lingp_mpc_ros.bo.episode import EpisodeOutcome
from lingp_mpc_ros.control import MpcParams, load_mpc_params
from lingp_mpc_ros.errors import DataError, ParameterError
from lingp_mpc_ros.roles.fly_params import FlyParams, load_fly_params
from lingp_mpc_ros.roles.force_estimator import ForceEstimatorCore
from lingp_mpc_ros.experiments.plans import FlightPlan, swap_plan
from lingp_mpc_ros.experiments.runner import FlightResult, run_flight
from lingp_mpc_ros.flightdata.config import FlightDataParams, load_flightdata_params
from lingp_mpc_ros.flightdata.samples import InteractionSamples
from lingp_mpc_ros.gp.model import GPModel
from lingp_mpc_ros.interfaces.reference_msgs import ReferenceTrack
from lingp_mpc_ros.planning import PlannerParams, load_planner_params, plan_pass_through


@dataclasses.dataclass(frozen=True)
class EpisodeParams:
    """Episode settings (params/table.yaml ``episode``).

    Attributes
    ----------
    start_separation_m
        x-y distance of the drones at the start (m), along x, as in the swap.
    cost_lead_s
        J is taken from ``cost_lead_s`` before the drones reach x* to the end of the hold (s).
    """

    start_separation_m: float = 0.5
    cost_lead_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("start_separation_m", "cost_lead_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"episode.{name} = {value!r}: expected a finite number >= 0")


def pass_through_plan(x_star_m: np.ndarray, planner: PlannerParams, fly: FlyParams,
                      params: EpisodeParams) -> FlightPlan:
    """Both drones from their start positions through x* = p_upper - p_lower and back.

    The lower drone starts at center - s/2 e_x, the upper one at center + s/2 e_x + x*_z e_z
    (the swap's start at height difference x*_z); the metric window is J's window.
    """
    x_star = np.asarray(x_star_m, dtype=float)
    if x_star.shape != (3,) or not np.all(np.isfinite(x_star)):
        raise DataError(f"x_star_m: expected 3 finite numbers (m), got {x_star_m!r}")
    center = np.asarray(planner.pass_through.center_m)
    half = np.array([0.5 * params.start_separation_m, 0.0, 0.0])
    lower_start = center - half
    upper_start = center + half + np.array([0.0, 0.0, x_star[2]])
    plan = plan_pass_through(lower_start, upper_start, x_star, planner.pass_through, 0.0)
    dt = planner.control_period_s

    def track(traj) -> ReferenceTrack:
        return ReferenceTrack.from_samples(traj.t_start_s, dt, traj.sample(dt).as_array())

    end = plan.lower.t_end_s
    window = (max(0.0, plan.t_meet_s - params.cost_lead_s), plan.t_leave_s)
    return FlightPlan("pass_through", {fly.lower_drone: track(plan.lower), fly.upper_drone: track(plan.upper)},
                      end, window)


def in_window(t_s: np.ndarray, window_s: tuple[float, float]) -> np.ndarray:
    """Boolean mask of the times ``t_s`` (s) inside the closed ``window_s`` (s), 1 ns tolerance."""
    t = np.asarray(t_s, dtype=float)
    return (t >= window_s[0] - 1e-9) & (t <= window_s[1] + 1e-9)


def mean_squared_z_error_m2(t_s: np.ndarray, z_error_m: np.ndarray, window_s: tuple[float, float]) -> float:
    """J: the mean squared z error (m^2) of the samples ``z_error_m`` (m) at ``t_s`` (s) in ``window_s``.

    NaN when no sample lies in the window (the caller decides whether that is a failure).
    """
    ez = np.asarray(z_error_m, dtype=float)[in_window(t_s, window_s)]
    return float(np.mean(ez**2)) if ez.size else float("nan")


def squared_z_cost_m2(result: FlightResult, lower: str, window_s: tuple[float, float]) -> float:
    """Mean squared z error (m^2) of drone ``lower`` over ``window_s`` (true positions)."""
    log = result.log
    i = log.names.index(lower)
    return mean_squared_z_error_m2(log.t_s, log.position_m[:, i, 2] - log.reference_m[:, i, 2], window_s)


def episode_controller(force_model_available: bool) -> str:
    """The lower drone's controller of an episode: LinMPC-LinGP with a force model, nominal LinMPC before."""
    return "linmpc_lingp" if force_model_available else "linmpc"


def episode_estimator(mpc_params: MpcParams, fly: FlyParams, flight_params: FlightDataParams) -> ForceEstimatorCore:
    """A fresh force-estimator core with the controllers' belief (mass, kf) and the believed rotor lag."""
    model = mpc_params.model
    return ForceEstimatorCore(model.mass_kg, model.kf_n_per_radps2, fly.estimator.motor_tau_s, flight_params)


def lower_drone_samples(samples: InteractionSamples, lower: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The BO's force data from an episode: (d (n, 3) m, f_z (n,) N, t (n,) s) of drone ``lower``, finite rows only.

    Two drones: one neighbour per row (K = 1); the supervisor's force GP is pairwise.
    """
    rows = samples.self_name == lower
    d = samples.d_m[rows][:, 0, :]
    f_z = samples.f_a_n[rows][:, 2]
    ok = np.all(np.isfinite(d), axis=1) & np.isfinite(f_z)
    return d[ok], f_z[ok], samples.t_s[rows][ok]


class PassThroughEpisode:
    """``episode(x_star_m, force_model) -> EpisodeOutcome`` for :func:`lingp_mpc_ros.bo.run_episodes`.

    Parameters
    ----------
    preset
        Simulator downwash preset.
    seed
        Base seed; episode k (from 0) flies with seed ``1000 * seed + k`` so that every
        episode sees fresh noise but a run is reproducible.
    params, fly, planner, mpc_params, flight_params
        Defaults: params/table.yaml ``episode``, params/fly.yaml, planner.yaml, mpc.yaml, gp.yaml.
    """

    def __init__(self, preset: str, seed: int, params: Optional[EpisodeParams] = None, fly: Optional[FlyParams] = None,
                 planner: Optional[PlannerParams] = None, mpc_params: Optional[MpcParams] = None,
                 flight_params: Optional[FlightDataParams] = None) -> None:
        self.preset = preset
        self.seed = int(seed)
        self.params = params or EpisodeParams()
        self.fly = fly or load_fly_params()
        self.planner = planner or load_planner_params()
        self.mpc_params = mpc_params or load_mpc_params()
        self.flight_params = flight_params or load_flightdata_params()
        self.count = 0
        self.last_result: Optional[FlightResult] = None

    def _estimator(self) -> ForceEstimatorCore:
        return episode_estimator(self.mpc_params, self.fly, self.flight_params)

    def __call__(self, x_star_m: np.ndarray, force_model: Optional[GPModel]) -> EpisodeOutcome:
        plan = pass_through_plan(x_star_m, self.planner, self.fly, self.params)
        estimator = self._estimator()
        controller = episode_controller(force_model is not None)
        result = run_flight(plan, controller, self.preset, 1000 * self.seed + self.count, gp_model=force_model,
                            fly=self.fly, mpc_params=self.mpc_params, estimator=estimator)
        self.count += 1
        self.last_result = result
        d, f_z, _ = lower_drone_samples(estimator.samples(), self.fly.lower_drone)
        cost = squared_z_cost_m2(result, self.fly.lower_drone, plan.metric_window_s)
        m = result.metrics
        info = {"controller": controller, "seed": 1000 * self.seed + self.count - 1, "rms_z_error_m": m.rms_z_error_m,
                "max_abs_z_error_m": m.max_abs_z_error_m, "min_separation_m": m.min_separation_m,
                "solver_failures": m.solver_failures}
        return EpisodeOutcome(d, f_z, cost, None, info)


class SwapEvaluation:
    """``evaluate(force_model) -> float``: RMS z error (m) of the lower drone on the swap at ``dz_m``.

    Nominal LinMPC when ``force_model`` is None, else LinMPC-LinGP; always the same seed, so
    successive evaluations differ only by the model.
    """

    def __init__(self, preset: str, seed: int, dz_m: float, fly: Optional[FlyParams] = None,
                 planner: Optional[PlannerParams] = None, mpc_params: Optional[MpcParams] = None) -> None:
        self.preset = preset
        self.seed = int(seed)
        self.fly = fly or load_fly_params()
        self.planner = planner or load_planner_params()
        self.mpc_params = mpc_params or load_mpc_params()
        self.plan = swap_plan(self.planner, dz_m, self.fly.lower_drone, self.fly.upper_drone)

    def __call__(self, force_model: Optional[GPModel]) -> float:
        controller = "linmpc" if force_model is None else "linmpc_lingp"
        result = run_flight(self.plan, controller, self.preset, self.seed, gp_model=force_model, fly=self.fly,
                            mpc_params=self.mpc_params)
        return float(result.metrics.rms_z_error_m)
