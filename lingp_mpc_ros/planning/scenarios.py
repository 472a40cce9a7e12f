"""Swarm scenarios: n drones whose paths put some of them in the others' downwash.

Two shapes, each a rest-to-rest minimum-jerk move between holds (all drones move at once):

``stacked swap`` (``swap_sss``, ``swap_sls``)
    n drones at n heights, ``dz_m`` apart, start on a circle of ``radius_m`` about the centre
    at angles ``heading_rad + 2 pi i / n`` and fly straight to the opposite point of the circle
    at their own height. Every path crosses the centre halfway through the move, so at that
    instant the drones stand in a vertical column: the lowest has all others above it, the
    highest none. With n = 2 this is the paper's swap (diameter = ``2 radius_m``), as in the
    Neural-Swarm swap flights, where each drone passes under the others.

``k over one`` (``k_over_one``)
    One drone hovers at the centre; k drones cross above it at heights ``dz_m``,
    ``dz_m + dz_step_m``, ..., each along a straight line through the centre of half length
    ``half_length_m``, the lines spread evenly over 180 degrees. All pass over the hovering
    drone at the same time: for a moment it has k drones above it.

Drone i of a scenario is named ``cf<i+1>`` from the bottom up (``cf1`` is the lowest), so the
pair scenario keeps today's lower ``cf1`` and upper ``cf2``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lingp_mpc_ros.errors import ParameterError
from lingp_mpc_ros.planning.min_jerk import MinJerkSegment, PiecewiseTrajectory
from lingp_mpc_ros.planning.planner_params import KOverOneParams, PlannerParams, StackedSwapParams


@dataclasses.dataclass(frozen=True)
class ScenarioPlan:
    """Trajectories of every drone of a scenario.

    Attributes
    ----------
    trajectories
        Drone name -> its trajectory (m, world), bottom to top.
    vehicles
        Drone name -> vehicle type (a name of params/vehicles.yaml).
    metric_window_s
        (start, end) sim time (s) over which tracking metrics are taken: the move and the final hold.
    """

    trajectories: dict[str, PiecewiseTrajectory]
    vehicles: dict[str, str]
    metric_window_s: tuple[float, float]

    @property
    def duration_s(self) -> float:
        return max(traj.t_end_s for traj in self.trajectories.values())


def drone_names(n: int) -> tuple[str, ...]:
    """The names of a scenario's n drones, bottom up."""
    return tuple(f"cf{i + 1}" for i in range(n))


def _move(start: np.ndarray, goal: np.ndarray, hold_before_s: float, duration_s: float,
          hold_after_s: float) -> PiecewiseTrajectory:
    segs = []
    if hold_before_s > 0:
        segs.append(MinJerkSegment.rest_to_rest(start, start, 0.0, hold_before_s))
    segs.append(MinJerkSegment.rest_to_rest(start, goal, hold_before_s, duration_s))
    if hold_after_s > 0:
        segs.append(MinJerkSegment.rest_to_rest(goal, goal, hold_before_s + duration_s, hold_after_s))
    return PiecewiseTrajectory(segs)


def plan_stacked_swap(params: StackedSwapParams) -> ScenarioPlan:
    """The stacked swap of ``params`` (module docstring); drones bottom up as ``params.vehicles``."""
    n = len(params.vehicles)
    center = np.asarray(params.center_m, dtype=float)
    names = drone_names(n)
    trajectories = {}
    for i, name in enumerate(names):
        angle = params.heading_rad + 2.0 * np.pi * i / n
        radial = params.radius_m * np.array([np.cos(angle), np.sin(angle), 0.0])
        lift = np.array([0.0, 0.0, i * params.dz_m])
        trajectories[name] = _move(center + radial + lift, center - radial + lift, params.hold_before_s,
                                   params.duration_s, params.hold_after_s)
    end = params.hold_before_s + params.duration_s + params.hold_after_s
    return ScenarioPlan(trajectories, dict(zip(names, params.vehicles)), (params.hold_before_s, end))


def plan_k_over_one(params: KOverOneParams) -> ScenarioPlan:
    """One drone hovering at the centre and ``params.k`` crossing above it (module docstring)."""
    center = np.asarray(params.center_m, dtype=float)
    names = drone_names(params.k + 1)
    end = params.hold_before_s + params.duration_s + params.hold_after_s
    trajectories = {names[0]: _move(center, center, 0.0, end, 0.0)}
    for j in range(params.k):
        angle = params.heading_rad + np.pi * j / params.k
        half = params.half_length_m * np.array([np.cos(angle), np.sin(angle), 0.0])
        lift = np.array([0.0, 0.0, params.dz_m + j * params.dz_step_m])
        trajectories[names[j + 1]] = _move(center - half + lift, center + half + lift, params.hold_before_s,
                                           params.duration_s, params.hold_after_s)
    vehicles = {names[0]: params.lower_vehicle, **{name: params.upper_vehicle for name in names[1:]}}
    return ScenarioPlan(trajectories, vehicles, (params.hold_before_s, end))


#: The swarm scenarios (:func:`plan_scenario`); with the paper's pair ``swap``
#: (:func:`~lingp_mpc_ros.planning.swap.plan_swap`) the names ``--scenario`` takes.
SWARM_SCENARIOS = ("swap_sss", "swap_sls", "k_over_one")
SCENARIOS = ("swap",) + SWARM_SCENARIOS


def _swarm_params(name: str, planner: PlannerParams) -> StackedSwapParams | KOverOneParams:
    if name not in SWARM_SCENARIOS:
        raise ParameterError(f"scenario = {name!r}: expected one of {SWARM_SCENARIOS}")
    return getattr(planner.scenarios, name)


def scenario_dz_m(name: str, planner: PlannerParams) -> float:
    """The height step (m) of scenario ``name`` in ``planner``: ``swap.dz_m`` for the pair swap."""
    return planner.swap.dz_m if name == "swap" else _swarm_params(name, planner).dz_m


def plan_scenario(name: str, planner: PlannerParams, dz_m: float | None = None) -> ScenarioPlan:
    """The swarm scenario ``name`` (one of :data:`SWARM_SCENARIOS`) with ``planner``'s parameters,
    its height step replaced by ``dz_m`` (m) if given."""
    params = _swarm_params(name, planner)
    if dz_m is not None:
        params = dataclasses.replace(params, dz_m=float(dz_m))
    if isinstance(params, KOverOneParams):
        return plan_k_over_one(params)
    return plan_stacked_swap(params)
