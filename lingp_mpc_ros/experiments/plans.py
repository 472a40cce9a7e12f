"""Flight plans of the experiments: the swap and the data-collection sweeps, as reference tracks."""

from __future__ import annotations

import dataclasses

import numpy as np

from lingp_mpc_ros.roles.fly_params import CollectParams
from lingp_mpc_ros.interfaces.reference_msgs import ReferenceTrack
from lingp_mpc_ros.planning import MinJerkSegment, PiecewiseTrajectory, PlannerParams, plan_scenario, plan_swap
from lingp_mpc_ros.planning.scenarios import scenario_dz_m


@dataclasses.dataclass(frozen=True)
class FlightPlan:
    """Reference tracks of every drone, the flight's duration and the metric window.

    Attributes
    ----------
    name
        ``"swap"`` or ``"collect"``.
    tracks
        Drone name -> :class:`ReferenceTrack` sampled at the control period from t = 0.
    duration_s
        Sim time to fly (s).
    metric_window_s
        (start, end) sim time (s) over which tracking metrics are taken.
    vehicles
        Drone name -> vehicle type (params/vehicles.yaml) for a swarm scenario: the simulator
        flies exactly these drones, each controller believes its own type. Empty: the drones
        and types of params/sim.yaml, and params/mpc.yaml's belief for all.
    """

    name: str
    tracks: dict
    duration_s: float
    metric_window_s: tuple[float, float]
    vehicles: dict = dataclasses.field(default_factory=dict)

    def sim_drones(self) -> dict:
        """The ``drones`` override of params/sim.yaml that flies this plan's swarm: each drone of
        ``vehicles`` with its type, at the plan's first point (m, world)."""
        return {d: {"model": vehicle, "start_position_m": [float(v) for v in self.tracks[d].at(0.0)[0, 0:3]]}
                for d, vehicle in self.vehicles.items()}


def _track(traj: PiecewiseTrajectory, dt_s: float) -> ReferenceTrack:
    return ReferenceTrack.from_samples(traj.t_start_s, dt_s, traj.sample(dt_s).as_array())


def swap_plan(planner: PlannerParams, dz_m: float, lower: str, upper: str) -> FlightPlan:
    """The paper's swap at height difference ``dz_m``; metrics over the exchange and the final hold.

    The window starts when the exchange starts (after ``hold_before_s``) and ends with the plan.
    """
    params = dataclasses.replace(planner.swap, dz_m=float(dz_m))
    plan = plan_swap(params, 0.0)
    dt = planner.control_period_s
    end = plan.lower.t_end_s
    return FlightPlan("swap", {lower: _track(plan.lower, dt), upper: _track(plan.upper, dt)}, end,
                      (params.hold_before_s, end))


def scenario_plan(name: str, planner: PlannerParams, dz_m: float | None = None, lower: str = "cf1",
                  upper: str = "cf2") -> FlightPlan:
    """Scenario ``name`` (:data:`~lingp_mpc_ros.planning.SCENARIOS`) as reference tracks.

    ``dz_m`` (m) replaces the scenario's height step (``swap.dz_m`` for the pair swap, whose
    drones are ``lower`` and ``upper``; ``dz_m`` of a stacked swap or of ``k_over_one``).
    """
    if name == "swap":
        return swap_plan(planner, scenario_dz_m(name, planner) if dz_m is None else dz_m, lower, upper)
    plan = plan_scenario(name, planner, dz_m)
    dt = planner.control_period_s
    return FlightPlan(name, {d: _track(traj, dt) for d, traj in plan.trajectories.items()}, plan.duration_s,
                      plan.metric_window_s, dict(plan.vehicles))


def collect_plan(params: CollectParams, center_m, dt_s: float, lower: str, upper: str) -> FlightPlan:
    """Sweeps of the upper drone over the hovering lower one, one per (lateral offset, height).

    The lower drone holds ``center_m``. The upper one flies d_x from -L to +L (then back) at
    each height difference in ``heights_m`` and each d_y in ``lateral_offsets_m``, changing
    height at the ends of the sweeps in ``climb_time_s``: d covers the interaction region.
    """
    center = np.asarray(center_m, dtype=float)
    half = params.lateral_half_range_m
    waypoints = []
    sign = -1.0
    for dy in params.lateral_offsets_m:
        for h in params.heights_m:
            waypoints.append(center + np.array([sign * half, dy, h]))
            sign = -sign
            waypoints.append(center + np.array([sign * half, dy, h]))
    t = 0.0
    segs = []
    start = waypoints[0]
    if params.hold_before_s > 0:
        segs.append(MinJerkSegment.rest_to_rest(start, start, t, params.hold_before_s))
        t += params.hold_before_s
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        # A sweep is a lateral move; between sweeps the drone changes height (or offset) at the end.
        duration = params.sweep_time_s if abs(a[0] - b[0]) > 1e-9 else params.climb_time_s
        segs.append(MinJerkSegment.rest_to_rest(a, b, t, duration))
        t += duration
    if params.hold_after_s > 0:
        segs.append(MinJerkSegment.rest_to_rest(waypoints[-1], waypoints[-1], t, params.hold_after_s))
        t += params.hold_after_s
    upper_traj = PiecewiseTrajectory(segs)
    lower_traj = PiecewiseTrajectory([MinJerkSegment.rest_to_rest(center, center, 0.0, t)])
    return FlightPlan("collect", {lower: _track(lower_traj, dt_s), upper: _track(upper_traj, dt_s)}, t,
                      (params.hold_before_s, t))
